"""What the paper claims in its simulation studies (Sec. VI, Figs. 11-14): the figures it states and its claims.

Only what the paper's text and captions say is here (its bar charts are not machine-readable). Each claim is
one comparison of two arms on one metric in one scene, with the effect size the paper states where it states
one; `travdata.eval.benchmark.stats.claims` tests each against a run.
"""

from __future__ import annotations

from dataclasses import dataclass

from travdata.errors import ConfigError

PAPER_FIGURES: dict[tuple[str, str, str, str], tuple[float, float]] = {
    ("estimator", "ours", "sparse", "trav_cost_s"): (2.23, 0.52),
    ("estimator", "tracking", "sparse", "trav_cost_s"): (3.14, 0.66),
    ("estimator", "sysid", "sparse", "trav_cost_s"): (3.44, 0.49),
    ("data", "mixed", "sparse", "speed_m_s"): (0.27, 0.06),
    ("data", "human", "sparse", "speed_m_s"): (0.23, 0.03),
}
"""(study, arm, scene, metric) -> (mean, std) as stated in the paper's Section VI."""

RELATIVE_TO = ("worse", "better")


@dataclass(frozen=True)
class Claim:
    """The paper's claim that arm `better` beats arm `worse` on `metric` in `scene`.

    Which way is better comes from the metric (evaluation.METRIC_SPECS). The effect in % is
    100 * advantage / mean(reference arm), where the advantage is the difference oriented so that a positive
    value agrees with the claim, and the reference arm is `worse` ("18 % reduction": (worse - better) / worse;
    "0.27 vs 0.23 m/s": (better - worse) / worse) or `better` ("outperforming depth-only by 133 %":
    (worse - better) / better, the only reading under which a cost can differ by more than 100 %).
    """

    study: str
    scene: str
    metric: str
    better: str
    worse: str
    paper_pct: float | None = None
    """The effect the paper states, in %; None where it states a direction only."""
    at_least: bool = False
    """The paper says "at least `paper_pct`" rather than giving the value."""
    relative_to: str = "worse"
    """Which arm's mean the % is relative to ('worse' | 'better')."""
    versus_scenes: tuple[str, ...] = ()
    """Non-empty for a claim that the advantage in `scene` exceeds its mean over these scenes (a drop)."""
    source: str = ""
    """Where the paper says so."""

    def __post_init__(self) -> None:
        if self.relative_to not in RELATIVE_TO:
            raise ConfigError(f"claim {self.id}: relative_to must be one of {RELATIVE_TO}, not {self.relative_to!r}")
        if self.paper_pct is not None and self.paper_pct <= 0:
            raise ConfigError(f"claim {self.id}: paper_pct must be > 0 (the sign is the claim's direction)")

    @property
    def id(self) -> str:
        """A stable key: study/scene/metric/better>worse (plus -vs-scenes for a drop)."""
        base = f"{self.study}/{self.scene}/{self.metric}/{self.better}>{self.worse}"
        return base + (f"-vs-{'+'.join(self.versus_scenes)}" if self.versus_scenes else "")

    def describe(self, higher_is_better: bool) -> str:
        """One line, e.g. 'trav_cost_s(ours) < trav_cost_s(tracking) in sparse'."""
        sign = ">" if higher_is_better else "<"
        text = f"{self.metric}({self.better}) {sign} {self.metric}({self.worse}) in {self.scene}"
        if self.versus_scenes:
            text = f"gap [{text}] larger than in {'/'.join(self.versus_scenes)}"
        return text

    def paper_effect(self) -> str:
        """The paper's stated effect as text ('>= 18 %', '29 %', '-')."""
        if self.paper_pct is None:
            return "direction only"
        return f"{'≥ ' if self.at_least else ''}{self.paper_pct:.0f} %"


_TEST_SCENES = ("sparse", "dense", "unseen")


def _estimator_claims() -> list[Claim]:
    out = []
    for scene in _TEST_SCENES:
        for worse, stated in (("tracking", (3.14 - 2.23) / 3.14), ("sysid", (3.44 - 2.23) / 3.44)):
            if scene == "sparse":
                src = f"Sec. VI-B: 2.23 vs {3.14 if worse == 'tracking' else 3.44} s in sparse obstacles"
                out.append(Claim("estimator", scene, "trav_cost_s", "ours", worse, 100 * stated, False, source=src))
            else:
                src = "Fig. 11: at least an 18 % reduction in traversability cost in all three test scenes"
                out.append(Claim("estimator", scene, "trav_cost_s", "ours", worse, 18.0, True, source=src))
    return out


def _methods_claims() -> list[Claim]:
    out = []
    for metric, pct in (("speed_m_s", 14.0), ("trav_cost_s", 12.0), ("collisions", 40.0)):
        for worse in ("sac", "sac_bc", "bc"):
            src = "Fig. 14: RLPD at least 14 %, 12 % and 40 % better on the three metrics in dense obstacles"
            out.append(Claim("methods", "dense", metric, "rlpd", worse, pct, True, source=src))
    for metric in ("speed_m_s", "trav_cost_s", "collisions"):
        for worse in ("sac", "bc"):
            src = "Sec. VI-E / Fig. 14: SAC with BC loss outperforms the other baselines (vanilla SAC, BC)"
            out.append(Claim("methods", "dense", metric, "sac_bc", worse, source=src))
    return out


PAPER_CLAIMS: tuple[Claim, ...] = (
    *_estimator_claims(),
    Claim(
        "inputs",
        "unseen",
        "trav_cost_s",
        "rgbd",
        "depth",
        133.0,
        relative_to="better",
        source="Fig. 12: RGB-D outperforms depth only by 133 % in traversability cost (unseen obstacles)",
    ),
    Claim("inputs", "unseen", "trav_cost_s", "rgb", "depth", source="Sec. VI-C: depth only has the highest cost"),
    Claim(
        "inputs",
        "unseen",
        "collisions",
        "rgbd",
        "rgb",
        93.0,
        source="Fig. 12: RGB-D has 93 % fewer collisions than RGB only in unseen obstacles",
    ),
    Claim(
        "inputs",
        "unseen",
        "collisions",
        "rgbd",
        "rgb",
        93.0,
        versus_scenes=("sparse", "dense"),
        source="Sec. VI-C: RGB only avoids obstacles about as well as RGB-D in sparse and dense obstacles but "
        "drops significantly in unseen ones (sized by Fig. 12's 93 %, the sparse/dense gap taken as ~0)",
    ),
    Claim(
        "data",
        "sparse",
        "speed_m_s",
        "mixed",
        "human",
        100 * (0.27 - 0.23) / 0.23,
        source="Sec. VI-D: 0.27 ± 0.06 vs 0.23 ± 0.03 m/s in sparse obstacles",
    ),
    Claim(
        "data",
        "sparse",
        "trav_cost_s",
        "mixed",
        "depth",
        source="Fig. 13 / Sec. VI-D: human demonstrations add low-cost trajectories",
    ),
    Claim(
        "data",
        "sparse",
        "collisions",
        "mixed",
        "depth",
        source="Fig. 13 / Sec. VI-D: human demonstrations add obstacle avoidance",
    ),
    *_methods_claims(),
)
"""Every claim of Sec. VI, study by study (Holm's correction runs over the claims of one study)."""


__all__ = ["PAPER_CLAIMS", "PAPER_FIGURES", "Claim"]
