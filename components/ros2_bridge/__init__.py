"""ros2-bridge: the robot on ROS 2's own Zenoh middleware (rmw_zenoh), no bridge process on the ROS side."""
