# Copyright 2026 The safe_linkage Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

# Given to an interface package's build as CMAKE_PROJECT_INCLUDE by scripts/bootstrap.
#
# The ros-jazzy-* wheels were built in manylinux containers: the CMake targets they export
# name that container's Python and NumPy include folders (/opt/python/cp311-cp311/...),
# which do not exist here, and CMake refuses a target that includes a missing folder. At
# the end of the package's own CMakeLists.txt (deferred, once every find_package has made
# its targets) those folders are replaced on the imported targets by this machine's:
# SAFE_LINKAGE_PYTHON_INCLUDE and SAFE_LINKAGE_NUMPY_INCLUDE. The installed wheels and the
# package's sources are left as they are.

function(safe_linkage_fix_wheel_include_dirs)
  get_directory_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT dirs OR NOT dirs MATCHES "/opt/python/cp311-cp311")
      continue()
    endif()
    list(TRANSFORM dirs REPLACE
      "^/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include$"
      "${SAFE_LINKAGE_NUMPY_INCLUDE}")
    list(TRANSFORM dirs REPLACE "^/opt/python/cp311-cp311/include/python3.11$"
      "${SAFE_LINKAGE_PYTHON_INCLUDE}")
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${dirs}")
  endforeach()
endfunction()

if(NOT SAFE_LINKAGE_PYTHON_INCLUDE OR NOT SAFE_LINKAGE_NUMPY_INCLUDE)
  message(FATAL_ERROR "set SAFE_LINKAGE_PYTHON_INCLUDE and SAFE_LINKAGE_NUMPY_INCLUDE")
endif()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL safe_linkage_fix_wheel_include_dirs)
