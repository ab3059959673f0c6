"""Demonstrators: the human stand-in goes round pools and obstacles, reacts late and wobbles; the policy slot."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.errors import ConfigError
from travdata.sim.camera import CameraConfig
from travdata.sim.demonstrators import (
    GreedyDemonstrator,
    HumanTeleop,
    PolicyDemonstrator,
    TeleopConfig,
    make_demonstrator,
)
from travdata.sim.planner_env import ObservationBuilder, PlannerEnvConfig
from travdata.sim.scene import Obstacle, Pool, SceneSpec
from travdata.sim.world import World

# The straight line to the goal crosses a pool, then a box.
SCENE = SceneSpec(
    name="crossing",
    seed=0,
    goal_seed=0,
    arena_half_m=6.0,
    start=(-4.0, 0.0, 0.0),
    goals=((4.5, 0.0),),
    pools=(Pool("disk", -1.5, 0.0, 0.0, (1.0,), 0.12),),
    obstacles=(Obstacle("box", 2.0, 0.0, 0.0, (0.4, 0.6, 0.6)),),
)


def _drive(demo: object, seconds: float = 40.0) -> World:
    world = World(SCENE, camera=None)
    world.reset()
    demo.reset(world, 0)  # type: ignore[attr-defined]
    for _ in range(round(seconds * 5)):
        command = demo.command(world, None)  # type: ignore[attr-defined]
        for _ in range(10):
            world.step(command)
        if world.done:
            break
    return world


def test_human_goes_round_pools_and_obstacles_where_greedy_does_not() -> None:
    human, greedy = _drive(HumanTeleop()), _drive(GreedyDemonstrator())
    assert human.done and human.truth.pool_time_s == 0.0 and human.truth.collision_count == 0
    assert greedy.truth.pool_time_s > 1.0 and greedy.truth.collision_count >= 1


def test_human_reacts_late_and_wobbles() -> None:
    world = World(SCENE, camera=None)
    world.reset()
    still = HumanTeleop(TeleopConfig(reaction_s=0.4, noise_std=(0.0, 0.0, 0.0)))
    still.reset(world, 0)
    first = [still.command(world, None) for _ in range(3)]
    np.testing.assert_allclose(first[0], 0.0)
    np.testing.assert_allclose(first[1], 0.0)  # 0.4 s = two planner steps before the first reaction
    assert first[2][0] > 0.1
    noisy_a, noisy_b = HumanTeleop(), HumanTeleop()
    noisy_a.reset(world, 1)
    noisy_b.reset(world, 2)
    a = np.array([noisy_a.command(world, None) for _ in range(10)])
    b = np.array([noisy_b.command(world, None) for _ in range(10)])
    assert np.abs(a - b).max() > 0.01  # the wobble differs between seeds ...
    noisy_a.reset(world, 1)
    np.testing.assert_allclose([noisy_a.command(world, None) for _ in range(10)], a)  # ... and repeats per seed


def test_policy_slot_integrates_clamped_changes() -> None:
    world = World(SCENE, camera=CameraConfig(width=16, height=12))
    world.reset()
    builder = ObservationBuilder(PlannerEnvConfig(camera=CameraConfig(width=16, height=12)))
    builder.reset(world.render())
    seen: list[tuple[str, ...]] = []

    def policy(obs: dict) -> np.ndarray:
        seen.append(tuple(sorted(obs)))
        return np.array([1.0, 0.0, -1.0])

    demo = PolicyDemonstrator(policy, max_delta=(0.2, 0.1, 0.4))
    demo.reset(world, 0)
    commands = [demo.command(world, builder.build(world, np.zeros(3))) for _ in range(6)]
    np.testing.assert_allclose(commands[0], (0.2, 0.0, -0.4))
    np.testing.assert_allclose(commands[-1], (0.8, 0.0, -1.0))  # clamped to the controller's bounds
    assert seen[0] == ("depth", "goal", "prev_action", "rgb", "velocity")
    with pytest.raises(ConfigError, match="observation"):
        demo.command(world, None)


def test_unknown_demonstrator_lists_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="human"):
        make_demonstrator("robot-overlord")
