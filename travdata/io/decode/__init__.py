"""Decoders from ROS message objects to numpy arrays and plain records."""

__all__: list[str] = []
