"""Process supervision and graph discovery used by scripts/bringup.py and the tests: starts nodes as child processes on a private ROS domain."""
