"""The paper's four studies as cells: which method, inputs, offline data and estimator each arm uses.

Every study varies one factor around the paper's choice (RLPD, RGB-D, mixed data, our estimator), so the
shared cell is one run reused by all four studies (runs are content-addressed).
"""

from __future__ import annotations

from dataclasses import dataclass

from travdata.errors import ConfigError

STUDIES = ("methods", "estimator", "inputs", "data")
"""Study names; `all` runs every one."""
CONTROL_METHODS = ("rlpd_no_offline", "sac_rlpd_critic")
"""Extra arms of the methods study (opt-in, `study_cells(..., controls=True)`): RLPD's learner without offline
data separates "offline data" from RLPD's network; vanilla SAC with RLPD's critic (LayerNorm, dropout, the same
ensemble) separates "network" from SAC's entropy target."""


@dataclass(frozen=True)
class Cell:
    """One arm of a study."""

    study: str
    arm: str
    """The arm's label in tables (e.g. 'rlpd', 'tracking', 'rgb', 'human')."""
    method: str = "rlpd"
    inputs: str = "rgbd"
    source: str = "mixed"
    estimator: str = "ours"

    def factors(self) -> dict[str, str]:
        """What defines the run apart from seed and profile."""
        return {"method": self.method, "inputs": self.inputs, "source": self.source, "estimator": self.estimator}


def study_cells(study: str, controls: bool = False) -> list[Cell]:
    """The arms of `study` (the paper's choice first); `controls` adds CONTROL_METHODS to the methods study."""
    if study == "methods":
        extra = CONTROL_METHODS if controls else ()
        return [Cell(study, m, method=m) for m in ("rlpd", "sac", "sac_bc", "bc", *extra)]
    if study == "estimator":
        return [Cell(study, e, estimator=e) for e in ("ours", "tracking", "sysid")]
    if study == "inputs":
        return [Cell(study, i, inputs=i) for i in ("rgbd", "depth", "rgb")]
    if study == "data":
        return [Cell(study, s, source=s) for s in ("mixed", "human", "depth")]
    raise ConfigError(f"unknown study {study!r}; choose one of {(*STUDIES, 'all')}")


def expand(study: str) -> list[str]:
    """`all` -> every study; a name -> [name]."""
    if study == "all":
        return list(STUDIES)
    study_cells(study)
    return [study]


__all__ = ["CONTROL_METHODS", "STUDIES", "Cell", "expand", "study_cells"]
