"""Number formats of the benchmark report: an estimate with its CI, a p-value."""

from __future__ import annotations

from typing import Any


def fmt_interval(iv: dict[str, Any] | None, digits: int = 2) -> str:
    """'0.52 [0.41, 0.60]'; '0.52 (n = 1, no CI)' for a single value; '-' where undefined."""
    if iv is None or iv.get("estimate") is None:
        return "-"
    est = f"{iv['estimate']:.{digits}f}"
    if iv.get("ci_low") is None:
        return f"{est} (n = 1, no CI)" if iv["n_seeds"] * iv["n_goals"] < 2 else f"{est} (no CI)"
    return f"{est} [{iv['ci_low']:.{digits}f}, {iv['ci_high']:.{digits}f}]"


def fmt_p(p: float | None) -> str:
    """A p-value to 3 significant digits; '-' where there is no test."""
    return "-" if p is None else f"{p:.3g}"


__all__ = ["fmt_interval", "fmt_p"]
