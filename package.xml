<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>safe_linkage</name>
  <version>0.1.0</version>
  <description>
    Simulation, preload control, injury monitoring and bag analysis for a passive
    spring-preloaded flexible safety linkage on collaborative robot arms.
  </description>
  <maintainer email="maintainers@safe-linkage.invalid">safe_linkage maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages the nodes, the launch file and the tests import. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- Python libraries with rosdep keys. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- The compiled kernel (arm_sim, sweeps and batches); everything runs without it, slower. -->
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- PyPI only (no rosdep key; pip install -c constraints.txt NAME..., see docs/ros2.md,
       "Python dependencies in a workspace"): mcap and mcap-ros2-support (the bag layer),
       dask and distributed (the sweep on a Dask cluster), foxglove-sdk (the live view of
       `safe-linkage run`), rosbags (tests: an independent bag reader). -->

  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>urdfdom_py</test_depend>
  <test_depend>python3-websockets</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
