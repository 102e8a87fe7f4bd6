"""ROS 2 nodes of this package (import rclpy; the core modules do not)."""
