"""Learners sharing one core: RLPD, vanilla SAC, SAC + BC and BC."""

__all__: list[str] = []
