"""Sugar's ROS edge: the Monitor node, the Launcher and their executables."""
