"""Scene specs: seeded determinism, schema round trip, placement rules and the pool contact priority."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from travdata.errors import ConfigError
from travdata.sim.scene import (
    GOAL_SEEDS,
    POOL_FRICTION_RANGE,
    SCENE_NAMES,
    Obstacle,
    Pool,
    SceneSpec,
    generate_scene,
    load_scene_spec,
)
from travdata.sim.world import World


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_same_seed_gives_identical_scene(name: str) -> None:
    assert generate_scene(name, seed=7).to_dict() == generate_scene(name, seed=7).to_dict()


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_different_seeds_give_different_layouts(name: str) -> None:
    a, b = generate_scene(name, seed=7), generate_scene(name, seed=8)
    assert a.obstacles != b.obstacles
    assert a.pools != b.pools


def test_goal_index_changes_goals_but_not_layout() -> None:
    a, b = generate_scene("sparse", goal_index=0), generate_scene("sparse", goal_index=1)
    assert (a.obstacles, a.pools) == (b.obstacles, b.pools)
    assert a.goals != b.goals
    assert (a.goal_seed, b.goal_seed) == GOAL_SEEDS[:2]


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_spec_round_trips_through_the_schema(name: str) -> None:
    spec = generate_scene(name)
    assert SceneSpec.from_dict(spec.to_dict()) == spec


def test_schema_rejects_unknown_obstacle_kind() -> None:
    data = generate_scene("sparse").to_dict()
    data["obstacles"][0]["kind"] = "piano"
    with pytest.raises(ConfigError, match="obstacles/0/kind"):
        SceneSpec.from_dict(data, where="test.json")


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_goals_are_clear_of_obstacles_and_pools(name: str) -> None:
    spec = generate_scene(name)
    goals = np.asarray(spec.goals)
    assert not spec.in_obstacle(goals, margin_m=0.5).any()
    assert not spec.on_pool(goals).any()
    assert all(POOL_FRICTION_RANGE[0] <= p.friction <= POOL_FRICTION_RANGE[1] for p in spec.pools)


def test_unseen_scene_alone_has_walls_and_humans() -> None:
    kinds = {n: {o.kind for o in generate_scene(n).obstacles} for n in SCENE_NAMES}
    assert {"wall", "human"} <= kinds["unseen"]
    assert all(not ({"wall", "human"} & kinds[n]) for n in ("train", "sparse", "dense"))
    assert len(generate_scene("dense").obstacles) > 2 * len(generate_scene("sparse").obstacles)


def test_feet_on_a_pool_use_the_pool_friction() -> None:
    spec = SceneSpec(
        name="pool",
        seed=0,
        goal_seed=0,
        arena_half_m=5.0,
        start=(0.0, 0.0, 0.0),
        goals=((4.0, 0.0),),
        pools=(Pool("rect", 0.0, 0.0, 0.3, (1.0, 1.0), 0.13),),
    )
    world = World(spec, camera=None)
    world.reset()
    d, m = world.data, world.model
    pool_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "pool_0")
    feet = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot") for leg in ("FR", "FL", "RR", "RL")}
    touched, others, frictions = set(), set(), []
    for _ in range(25):  # half a second standing
        world.step((0.0, 0.0, 0.0))
        for (g1, g2), mu in zip(d.contact.geom[: d.ncon].tolist(), d.contact.friction[: d.ncon, 0], strict=True):
            foot = g1 if g1 in feet else g2
            (touched if {g1, g2} == {foot, pool_geom} else others).add(foot)
            frictions.append(mu)
    assert touched == feet  # every foot stands on the pool ...
    assert not others  # ... and none reaches the grass below it
    assert np.allclose(frictions, 0.13)  # the pool's friction wins over the feet's 0.8


def test_obstacle_footprint_contains_its_centre_only_nearby() -> None:
    wall = Obstacle("wall", 1.0, 2.0, math.pi / 2, (1.5, 0.08, 1.0))
    inside = wall.contains(np.array([[1.0, 3.4], [1.0, 0.6]]))
    outside = wall.contains(np.array([[1.3, 2.0], [1.0, 3.6]]))
    assert inside.all() and not outside.any()


def test_bad_sizes_are_rejected() -> None:
    with pytest.raises(ConfigError, match="cone"):
        Obstacle("cone", 0.0, 0.0, 0.0, (0.2,))


def test_spec_file_written_by_view_loads_back(tmp_path: Path) -> None:
    from travdata.cli.app import app
    from typer.testing import CliRunner

    spec_path = tmp_path / "dense.json"
    result = CliRunner().invoke(
        app, ["sim", "view", "--scene", "dense", "--out", str(tmp_path / "d.png"), "--write-spec", str(spec_path)]
    )
    assert result.exit_code == 0, result.output
    assert load_scene_spec(spec_path) == generate_scene("dense")


def test_broken_spec_file_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "seed": 0}')
    with pytest.raises(ConfigError, match=r"(?s)bad\.json.*goals"):
        load_scene_spec(bad)
