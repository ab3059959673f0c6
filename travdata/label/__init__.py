"""Traversability estimation from the locomotion critic, and relabelling datasets with rewards."""

__all__: list[str] = []
