"""A recorded simulated run across grass and a pool, converted and relabelled with the built-in estimator."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.io import features as F
from travdata.io.dataset import LocalDataset
from travdata.label.estimator_file import load_estimator
from travdata.label.relabel import relabel_dataset


@pytest.fixture(scope="module")
def sim_dataset(tmp_path_factory):
    """40 s of the greedy demonstrator in the training scene (it walks through a pool), converted at 5 Hz."""
    from travdata.sim.record import record
    from travdata.sim.scene import generate_scene

    base = tmp_path_factory.mktemp("sim")
    summary = record(
        base / "run.mcap",
        scene=generate_scene("train", None, 2),
        demonstrator="greedy",
        seconds=40.0,
        fmt="mcap",
        seed=0,
    )
    assert summary.pool_time_s > 3.0, "the run must spend time on pool ground for the test to mean anything"
    from travdata.cli.app import app
    from typer.testing import CliRunner

    out = base / "converted"
    result = CliRunner().invoke(app, ["convert", "logs", str(base / "run.mcap"), "--out", str(out), "--fps", "5"])
    assert result.exit_code == 0, result.output
    return out


def test_pool_frames_cost_clearly_more_than_grass_frames(sim_dataset, tmp_path):
    loaded = load_estimator("builtin")
    out = tmp_path / "relabelled"
    relabel_dataset(sim_dataset, out, loaded)
    cols = LocalDataset(out, check_videos=False).columns([F.TRAV_COST, F.TRAV_WEIGHT, F.GT_ON_POOL, F.NEXT_REWARD])
    cost = cols[F.TRAV_COST].reshape(-1)
    pool = cols[F.GT_ON_POOL].reshape(-1) > 0.5
    assert 5 <= pool.sum() <= len(pool) - 5
    w1 = cols[F.TRAV_WEIGHT]
    assert np.all((w1 >= 0) & (w1 <= 1))
    # "clearly": the gap exceeds three standard errors of the difference of means
    se = np.sqrt(cost[pool].var() / pool.sum() + cost[~pool].var() / (~pool).sum())
    assert cost[pool].mean() - cost[~pool].mean() > 3 * se, (cost[pool].mean(), cost[~pool].mean(), se)


def test_rgb_and_depth_videos_are_copied_unchanged(sim_dataset, tmp_path):
    out = tmp_path / "relabelled"
    relabel_dataset(sim_dataset, out, load_estimator("builtin"))
    videos = sorted((sim_dataset / "videos").rglob("*.mp4"))
    keys = {p.relative_to(sim_dataset).parts[1] for p in videos}
    assert {F.RGB, F.DEPTH} <= keys
    for src in videos:
        assert (out / src.relative_to(sim_dataset)).read_bytes() == src.read_bytes()
