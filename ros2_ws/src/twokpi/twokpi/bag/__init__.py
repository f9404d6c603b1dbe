"""Bags without rosbag2: a rosbag2-compatible MCAP writer, reader, recovery, replay timing
and plots, in plain Python (no rclpy here; the ROS side is in `twokpi.nodes`)."""
