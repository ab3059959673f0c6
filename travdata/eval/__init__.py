"""Learners (RLPD, SAC, SAC+BC, BC) and the benchmark harness that trains and scores them."""

__all__: list[str] = []
