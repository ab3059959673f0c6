"""Reading robot logs (ROS1, ROS2, MCAP), decoding messages, and writing LeRobot datasets."""

__all__: list[str] = []
