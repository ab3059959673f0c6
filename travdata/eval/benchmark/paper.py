"""What the paper reports for its four simulation studies: figures it states and orderings it claims.

Only the numbers written in the paper's text are here (its bar charts are not machine-readable); the
orderings are the qualitative claims of each study's paragraph, checked against our measurements.
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_FIGURES: dict[tuple[str, str, str, str], tuple[float, float]] = {
    ("estimator", "ours", "sparse", "trav_cost_s"): (2.23, 0.52),
    ("estimator", "tracking", "sparse", "trav_cost_s"): (3.14, 0.66),
    ("estimator", "sysid", "sparse", "trav_cost_s"): (3.44, 0.49),
    ("data", "mixed", "sparse", "speed_m_s"): (0.27, 0.06),
    ("data", "human", "sparse", "speed_m_s"): (0.23, 0.03),
}
"""(study, arm, scene, metric) -> (mean, std) as stated in the paper's Section VI."""


@dataclass(frozen=True)
class Ordering:
    """A claim `better` beats `worse` on `metric` in `scene` (lower is better unless `higher`)."""

    study: str
    scene: str
    metric: str
    better: str
    worse: str
    higher: bool = False
    source: str = ""
    """Where the paper says so."""

    def describe(self) -> str:
        sign = ">" if self.higher else "<"
        return f"{self.metric}({self.better}) {sign} {self.metric}({self.worse}) in {self.scene}"


def _all(
    study: str, better: str, worse: list[str], metric: str, higher: bool, scenes: tuple[str, ...], source: str
) -> list[Ordering]:
    return [Ordering(study, s, metric, better, w, higher, source) for s in scenes for w in worse]


_ALL_SCENES = ("sparse", "dense", "unseen")
PAPER_ORDERINGS: list[Ordering] = [
    *_all(
        "estimator",
        "ours",
        ["tracking", "sysid"],
        "trav_cost_s",
        False,
        _ALL_SCENES,
        "Fig. 11: at least 18% lower traversability cost in all three test scenes",
    ),
    Ordering(
        "inputs", "unseen", "trav_cost_s", "rgbd", "depth", False, source="Fig. 12: depth only has the highest cost"
    ),
    Ordering(
        "inputs", "unseen", "trav_cost_s", "rgb", "depth", False, source="Fig. 12: depth only has the highest cost"
    ),
    Ordering(
        "inputs", "unseen", "collisions", "rgbd", "rgb", False, source="Fig. 12: 93% fewer collisions than RGB only"
    ),
    Ordering("data", "sparse", "speed_m_s", "mixed", "human", True, source="Sec. VI-D: 0.27 vs 0.23 m/s"),
    Ordering(
        "data",
        "sparse",
        "trav_cost_s",
        "mixed",
        "depth",
        False,
        source="Fig. 13: human demonstrations add low-cost trajectories",
    ),
    Ordering(
        "data",
        "sparse",
        "collisions",
        "mixed",
        "depth",
        False,
        source="Fig. 13: human demonstrations add obstacle avoidance",
    ),
    *_all(
        "methods",
        "rlpd",
        ["sac", "sac_bc", "bc"],
        "speed_m_s",
        True,
        ("dense",),
        "Fig. 14: RLPD at least 14/12/40% better on the three metrics in dense obstacles",
    ),
    *_all("methods", "rlpd", ["sac", "sac_bc", "bc"], "trav_cost_s", False, ("dense",), "Fig. 14"),
    *_all("methods", "rlpd", ["sac", "sac_bc", "bc"], "collisions", False, ("dense",), "Fig. 14"),
]
"""The paper's qualitative claims per study."""


__all__ = ["PAPER_FIGURES", "PAPER_ORDERINGS", "Ordering"]
