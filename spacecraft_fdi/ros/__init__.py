# SPDX-License-Identifier: Apache-2.0
"""ROS 2 adapters: message conversion, QoS, the sim_node and fdi_node (imports rclpy)."""
