# The skips .ci/run expects, each with why (test/support/skips.py reads this). Any other skip
# fails the run: a skip is for an external tool that is absent, never for a defect of the
# package, and a missing module of the package's own dependencies is a failure.
#
# None is expected: scripts/bootstrap builds tf2_msgs into .venv (so the TF tests run), .ci/run
# builds the ros2 command line, and websockets is among the test requirements.
[]
