"""Benchmark statistics on synthetic data with known answers: shifts, coverage, Holm, power, verdicts, metrics."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.eval.benchmark.evaluation import GoalTable, episode_metrics, merged_collisions
from travdata.eval.benchmark.stats.claims import StatsSettings, contrast, summarise, verdict
from travdata.eval.benchmark.stats.resampling import (
    Interval,
    hier_mean,
    hierarchical_bootstrap,
    minimal_detectable_effect,
)
from travdata.eval.benchmark.stats.significance import (
    holm,
    iqm,
    paired_permutation_p,
    probability_of_improvement,
    seeds_needed,
    smallest_attainable_p,
)

FAST = StatsSettings(n_boot=400)


def paired_tables(
    rng: np.random.Generator, shift: float, seeds: int, goals: int, seed_sd: float = 0.3, noise_sd: float = 0.3
) -> tuple[GoalTable, GoalTable]:
    """Two arms on the same goals: shared goal difficulty, own seed effects and noise; a = b + shift."""
    difficulty = rng.normal(0, 1.0, goals)
    b = 1.0 + difficulty + rng.normal(0, seed_sd, (seeds, 1)) + rng.normal(0, noise_sd, (seeds, goals))
    a = 1.0 + shift + difficulty + rng.normal(0, seed_sd, (seeds, 1)) + rng.normal(0, noise_sd, (seeds, goals))
    s = tuple(range(seeds))
    return GoalTable(s, a), GoalTable(s, b)


@pytest.mark.parametrize("shift", [0.6, -0.6])
def test_a_known_shift_is_detected_with_its_sign(shift: float) -> None:
    a, b = paired_tables(np.random.default_rng(1), shift, seeds=8, goals=10)
    c = contrast(
        {"dense": a}, {"dense": b}, {"dense": 1.0}, higher_is_better=True, reference="b", settings=FAST, name="x"
    )
    assert np.sign(c.advantage.estimate) == np.sign(shift)
    assert c.advantage.low * c.advantage.high > 0  # the CI excludes zero
    assert c.p_value is not None and c.p_value < 0.05
    assert (c.poi > 0.5) == (shift > 0)


def test_lower_is_better_flips_the_advantage() -> None:
    a, b = paired_tables(np.random.default_rng(2), -0.6, seeds=8, goals=10)  # a has the lower cost
    c = contrast({"s": a}, {"s": b}, {"s": 1.0}, higher_is_better=False, reference="b", settings=FAST, name="x")
    assert c.advantage.estimate > 0
    assert c.effect_pct.estimate == pytest.approx(100 * c.advantage.estimate / hier_mean(b.values))


def test_paired_ci_covers_the_true_difference_at_about_the_nominal_rate() -> None:
    rng = np.random.default_rng(3)
    shift, covered, trials = 0.25, 0, 300
    for _ in range(trials):
        a, b = paired_tables(rng, shift, seeds=10, goals=8)
        reps = hierarchical_bootstrap({"s": [a.values, b.values]}, 400, rng)["s"]
        iv = Interval.from_replicates(hier_mean(a.values) - hier_mean(b.values), reps[0] - reps[1], 0.95, 10, 8)
        covered += iv.low <= shift <= iv.high
    # The percentile bootstrap under-covers a little with 10 seeds (sqrt(9/10) of the spread): ~0.93 expected.
    assert 0.88 <= covered / trials <= 0.99


def test_bootstrap_resamples_arms_pairwise() -> None:
    """Two identical tables give identical replicates, so their paired difference has no spread."""
    x = np.random.default_rng(4).normal(size=(5, 6))
    reps = hierarchical_bootstrap({"s": [x, x.copy()]}, 200, np.random.default_rng(0))["s"]
    assert np.array_equal(reps[0], reps[1]) and np.std(reps[0]) > 0


def test_holm_on_a_known_list_keeps_untested_claims() -> None:
    adjusted = holm([0.01, None, 0.04, 0.03, 0.005])
    assert adjusted[1] is None
    np.testing.assert_allclose([adjusted[i] for i in (0, 2, 3, 4)], [0.03, 0.06, 0.06, 0.02])


@pytest.mark.parametrize(("seeds", "expected"), [(5, 2 / 32), (3, 2 / 8)])
def test_permutation_test_is_exact_over_seeds(seeds: int, expected: float) -> None:
    p = paired_permutation_p(np.linspace(0.1, 0.5, seeds), np.random.default_rng(0))
    assert p == pytest.approx(expected) and p == pytest.approx(smallest_attainable_p(seeds))


def test_permutation_test_needs_two_seeds() -> None:
    assert paired_permutation_p([0.4], np.random.default_rng(0)) is None
    assert smallest_attainable_p(1) == 1.0


def test_seeds_needed_for_holm_grows_with_the_claims() -> None:
    assert seeds_needed(1) == 6  # 2 / 2^6 = 0.031 < 0.05; 2 / 2^5 = 0.0625 is not
    assert seeds_needed(15) == 10  # 15 * 2 / 2^10 = 0.029
    assert seeds_needed(15) > seeds_needed(3)


def test_mde_shrinks_as_one_over_root_goals() -> None:
    rng = np.random.default_rng(5)
    mde = {}
    for goals in (10, 40):
        a, b = paired_tables(rng, 0.0, seeds=4, goals=goals, seed_sd=0.0, noise_sd=1.0)
        reps = hierarchical_bootstrap({"s": [a.values, b.values]}, 2000, rng)["s"]
        mde[goals] = minimal_detectable_effect(float(np.std(reps[0] - reps[1], ddof=1)))
    assert mde[10] / mde[40] == pytest.approx(2.0, rel=0.25)


def test_mde_is_2_8_standard_errors() -> None:
    assert minimal_detectable_effect(1.0) == pytest.approx(1.96 + 0.8416, abs=1e-3)
    assert minimal_detectable_effect(None) is None


def test_iqm_drops_the_outer_quartiles() -> None:
    assert iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == pytest.approx(4.5)


@pytest.mark.parametrize(("higher", "expected"), [(True, 1.0), (False, 0.0)])
def test_probability_of_improvement_follows_the_metric_direction(higher: bool, expected: float) -> None:
    assert probability_of_improvement([3.0, 4.0], [1.0, 2.0], higher) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({"n_seeds": 1}, "underpowered"),
        ({"holm_floor": 0.5}, "underpowered"),
        ({"p_holm": 0.01}, "reproduced"),
        ({"p_holm": 0.01, "advantage": -1.0}, "not reproduced"),
        ({"p_holm": 0.4, "mde": 0.1, "paper_sized": 0.2}, "not reproduced"),
        ({"p_holm": 0.4, "mde": 0.3, "paper_sized": 0.2}, "underpowered"),
    ],
)
def test_verdict_rule(kwargs: dict, expected: str) -> None:
    base = {
        "n_seeds": 10,
        "advantage": 1.0,
        "p_holm": 0.2,
        "mde": 1.0,
        "paper_sized": 0.5,
        "holm_floor": 0.002,
        "alpha": 0.05,
        "seeds_for_holm": 8,
    }
    assert verdict(**{**base, **kwargs})[0] == expected


def test_contacts_closer_than_a_second_merge() -> None:
    assert merged_collisions([[1.0, 1.2], [1.5, 1.7], [5.0, 5.2]]) == 2
    assert merged_collisions([[1.0, 1.2], [2.2, 2.4]]) == 2  # a 1.0 s gap is not closer than 1 s
    assert merged_collisions([]) == 0


def _episode(success: bool, contacts: list | None = None) -> dict:
    ep = {
        "goal": [3.0, 4.0],
        "start": [0.0, 0.0],
        "success": float(success),
        "time_s": 10.0,
        "path_length_m": 8.0,
        "trav_cost_s": 2.0,
        "collisions": 3.0,
        "fallen": False,
        "trajectory": [[0.0, 0.0], [3.0, 4.0] if success else [0.0, 1.0]],
    }
    if contacts is not None:
        ep["contacts_s"] = contacts
    return ep


def test_episode_metrics_split_successes_and_progress() -> None:
    ok = episode_metrics(_episode(True, [[1.0, 1.2], [1.4, 1.6]]))
    assert ok["progress_speed_m_s"] == pytest.approx(0.5)  # 5 m straight line in 10 s
    assert ok["trav_cost_success_s"] == 2.0 and ok["trav_cost_per_m"] == pytest.approx(0.25)
    assert ok["collisions_merged"] == 1.0 and ok["collisions"] == 3.0
    failed = episode_metrics(_episode(False))
    assert failed["trav_cost_success_s"] is None and failed["speed_success_m_s"] is None
    assert failed["progress_speed_m_s"] == pytest.approx((5.0 - np.hypot(3.0, 3.0)) / 10.0)
    assert failed["collisions_merged"] is None  # a record from before contact intervals were stored


def test_success_only_metrics_pair_the_goals_both_arms_reached() -> None:
    a = GoalTable((0, 1), np.array([[1.0, np.nan, 3.0], [1.0, 2.0, np.nan]]))
    b = GoalTable((0, 1), np.array([[2.0, 5.0, np.nan], [2.0, 2.0, 2.0]]))
    c = contrast({"s": a}, {"s": b}, {"s": 1.0}, higher_is_better=True, reference="b", settings=FAST, name="x")
    # seed 0: only goal 0 is shared (1 - 2); seed 1: goals 0 and 1 ((1 - 2) + (2 - 2)) / 2
    assert c.per_seed == pytest.approx([-1.0, -0.5])
    assert c.advantage.estimate == pytest.approx(-0.75)


def _data_study_doc(seeds: int, mixed_speed: float) -> dict:
    """A results document's runs for the data study: per-goal records with a chosen speed for 'mixed'."""
    rng = np.random.default_rng(6)
    runs = []
    for arm, speed, cost, coll in (("mixed", mixed_speed, 1.0, 1.0), ("human", 0.3, 1.0, 1.0), ("depth", 0.4, 3, 6)):
        for s in range(seeds):
            episodes = []
            for k in range(6):
                t = 20.0
                ep = _episode(True, [])
                ep.update(
                    goal_index=k,
                    time_s=t,
                    path_length_m=float(speed * t + rng.normal(0, 0.2)),
                    trav_cost_s=float(max(0.0, cost + rng.normal(0, 0.2))),
                    collisions=float(coll + rng.integers(0, 2)),
                )
                episodes.append(ep)
            runs.append(
                {
                    "run_id": f"{arm}-s{s}",
                    "spec": {"seed": s, "method": "rlpd"},
                    "cells": [{"study": "data", "arm": arm}],
                    "scenes": {"sparse": {"episodes": episodes}},
                }
            )
    return {"runs": runs}


@pytest.mark.parametrize(("seeds", "mixed_speed", "expected"), [(8, 0.5, "reproduced"), (8, 0.2, "not reproduced")])
def test_claims_get_verdicts_from_the_data(seeds: int, mixed_speed: float, expected: str) -> None:
    stats = summarise(_data_study_doc(seeds, mixed_speed), FAST)
    claims = {c["id"]: c for c in stats["claims"]}
    speed = claims["data/sparse/speed_m_s/mixed>human"]
    assert speed["verdict"] == expected, speed["reason"]
    assert speed["claims_in_family"] == 3
    assert claims["data/sparse/trav_cost_s/mixed>depth"]["verdict"] == "reproduced"
    assert set(speed["robust"]) == {"speed_success_m_s", "progress_speed_m_s"}


def test_one_seed_is_underpowered_and_gives_no_seed_level_test() -> None:
    stats = summarise(_data_study_doc(1, 0.5), FAST)
    assert {c["verdict"] for c in stats["claims"]} == {"underpowered"}
    assert all(c["p_value"] is None for c in stats["claims"])


@pytest.mark.parametrize(("test", "expected"), [("permutation", "underpowered"), ("t", "reproduced")])
def test_five_seeds_reach_holm_only_with_the_t_test(test: str, expected: str) -> None:
    stats = summarise(_data_study_doc(5, 0.5), StatsSettings(n_boot=400, test=test))
    speed = next(c for c in stats["claims"] if c["id"] == "data/sparse/speed_m_s/mixed>human")
    assert speed["verdict"] == expected, speed["reason"]


def test_an_unknown_test_is_refused() -> None:
    from travdata.errors import ConfigError

    with pytest.raises(ConfigError, match="permutation"):
        StatsSettings(test="bayes")


def test_curve_area_is_the_mean_return_along_training() -> None:
    from travdata.eval.benchmark.stats.curves import curve_auc

    assert curve_auc([0, 10, 20], [0, 10, 10]) == pytest.approx(7.5)
    assert curve_auc([0, 10, 20], [0, 10, 10]) > curve_auc([0, 10, 20], [0, 0, 10])  # sooner is better
    assert curve_auc([5], [3.0]) == 3.0 and curve_auc([], []) is None


def test_learning_curve_stats_pair_seeds_against_the_first_arm() -> None:
    from travdata.eval.benchmark.stats.curves import learning_curve_stats

    runs = []
    for arm, level in (("rlpd", 2.0), ("sac", 1.0)):
        for s in range(6):
            curve = [{"charts/env_steps": float(x), "eval/return": level * x / 10 + 0.01 * s} for x in (0, 10)]
            runs.append(
                {"spec": {"seed": s, "method": arm}, "cells": [{"study": "methods", "arm": arm}], "curve": curve}
            )
    rows = {r["arm"]: r for r in learning_curve_stats({"runs": runs}, FAST)}
    assert rows["rlpd"]["auc"]["estimate"] == pytest.approx(1.0 + 0.025, abs=1e-9)
    assert rows["sac"]["versus"] == "rlpd" and rows["sac"]["advantage_of_reference"]["estimate"] == pytest.approx(0.5)
    assert rows["sac"]["p_value"] == pytest.approx(2 / 64)


def _budget_run(arm: str, seed: int, success_by_fraction: dict[float, float]) -> dict:
    """A stored run whose test-scene success rate is given per budget fraction (1.0 = the final scores)."""

    def scenes(success: float) -> dict:
        return {s: {"success": success, "trav_cost_s": 1.0, "speed_m_s": 0.5} for s in ("sparse", "dense")}

    budget = [
        {"fraction": f, "steps": int(f * 100), "scenes": scenes(v)} for f, v in success_by_fraction.items() if f < 1
    ]
    return {
        "spec": {"seed": seed, "method": arm},
        "cells": [{"study": "methods", "arm": arm}],
        "scenes": scenes(success_by_fraction[1.0]),
        "budget_scenes": budget,
    }


def test_budget_curves_score_sooner_learning_higher_at_the_same_final_score() -> None:
    from travdata.eval.benchmark.stats.budgets import budget_curve_stats

    runs = [_budget_run("rlpd", s, {0.25: 0.6, 0.5: 0.8, 1.0: 1.0}) for s in range(5)]
    runs += [_budget_run("sac", s, {0.25: 0.0 + 0.02 * s, 0.5: 0.4, 1.0: 1.0}) for s in range(5)]
    rows = {(r["arm"], r["metric"]): r for r in budget_curve_stats({"runs": runs}, FAST)}
    rlpd, sac = rows[("rlpd", "success")], rows[("sac", "success")]
    assert rlpd["fractions"] == [0.25, 0.5, 1.0] and rlpd["seeds"] == [0, 1, 2, 3, 4]
    assert [iv["estimate"] for iv in rlpd["at_fraction"]] == pytest.approx([0.6, 0.8, 1.0])
    # trapezoid over [0.25, 1] / 0.75: (0.25 * 0.7 + 0.5 * 0.9) / 0.75
    assert rlpd["auc"]["estimate"] == pytest.approx((0.25 * 0.7 + 0.5 * 0.9) / 0.75)
    assert sac["versus"] == "rlpd"
    assert sac["advantage_of_reference"]["estimate"] > 0.1  # the same final success, reached later
    assert sac["p_value"] == pytest.approx(2 / 32)  # every seed agrees: the exact test's floor at 5 seeds
    # Lower-is-better metrics flip the sign: equal traversability cost gives no advantage.
    assert rows[("sac", "trav_cost_s")]["advantage_of_reference"]["estimate"] == pytest.approx(0.0)


def test_runs_without_budget_scores_give_their_final_point_only() -> None:
    from travdata.eval.benchmark.stats.budgets import budget_curve_stats

    run = _budget_run("bc", 0, {1.0: 0.5})
    del run["budget_scenes"]
    (row,) = [r for r in budget_curve_stats({"runs": [run]}, FAST) if r["metric"] == "success"]
    assert row["fractions"] == [1.0] and row["auc"]["estimate"] == pytest.approx(0.5)
