# The skips .ci/run expects, each with why (test/support/skips.py reads this). Any other skip
# fails the run: a skip is for an external tool that is absent, never for a defect of the
# package, and a missing module of the package's own dependencies is a failure.

- name: tf2_msgs
  tests: test/test_frames_bag.py::*
  reason: tf2_msgs is not installed
  why: >-
    the ros-jazzy-* wheels on PyPI have no tf2_msgs, so .venv's arm_sim publishes no /tf or
    /tf_static and the TF test of the recorded frames cannot run. Drop this entry once
    scripts/bootstrap builds tf2_msgs into .venv.
