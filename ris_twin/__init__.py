"""ris_twin: a ROS 2 digital twin of rolling-type isolation systems (RIS) on a shake table.

The physics (model, motion, sensors) and the streaming engine (twin) are plain numpy; only
``ris_twin.nodes`` imports rclpy.
"""

__version__ = "0.1.0"
