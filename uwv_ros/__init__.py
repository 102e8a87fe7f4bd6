"""The thin ROS 2 layer shared by the uwv nodes: topic graph, message conversion, parameter
declaration, the start barrier and the node main loop. Imports rclpy; the math core does not."""
