"""ROS 2 adapters: message conversion, QoS, the sim_node and fdi_node (imports rclpy)."""
