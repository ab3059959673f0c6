"""World ground truth in constructed situations: collisions, pool time, goal switching, path length."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from travdata.sim.controller import TrotController
from travdata.sim.scene import Obstacle, Pool, SceneSpec
from travdata.sim.world import World


def _spec(**kw: object) -> SceneSpec:
    base: dict[str, object] = dict(
        name="constructed", seed=0, goal_seed=0, arena_half_m=6.0, start=(0.0, 0.0, 0.0), goals=((5.0, 5.0),)
    )
    base.update(kw)
    return SceneSpec(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", ["box", "tree", "wall"])
def test_walking_into_an_obstacle_is_a_collision(kind: str) -> None:
    size = {"box": (0.3, 0.6, 0.6), "tree": (0.2, 2.0), "wall": (1.0, 0.08, 1.0)}[kind]
    yaw = np.pi / 2 if kind == "wall" else 0.0
    world = World(_spec(obstacles=(Obstacle(kind, 1.0, 0.0, yaw, size),)), camera=None)
    world.reset()
    assert not world.truth.collided
    truths = [world.step((0.6, 0.0, 0.0)) for _ in range(150)]
    first = next(i for i, t in enumerate(truths) if t.collided)
    face_x = 1.0 - {"box": 0.3, "tree": 0.2, "wall": 0.08}[kind]
    # The trunk centre is at most a head plus a stride (0.35 m) short of the face when contact starts.
    assert face_x - 0.35 < truths[first].xy[0] < face_x
    assert truths[-1].collision_count >= 1
    assert truths[-1].collision_time_s >= 0.02


def test_walking_in_the_open_has_no_collision() -> None:
    world = World(_spec(obstacles=(Obstacle("box", 1.0, 2.0, 0.0, (0.3, 0.3, 0.6)),)), camera=None)
    world.reset()
    truths = [world.step((0.6, 0.0, 0.0)) for _ in range(100)]
    assert not any(t.collided for t in truths) and truths[-1].collision_count == 0


def test_time_on_a_pool_is_counted() -> None:
    pool = Pool("disk", 1.5, 0.0, 0.0, (0.6,), 0.15)
    world = World(_spec(pools=(pool,)), camera=None)
    world.reset()
    truths = [world.step((0.5, 0.0, 0.0)) for _ in range(250)]
    on = np.array([t.on_pool for t in truths])
    expected = np.array([pool.contains(np.array([t.xy]))[0] for t in truths])
    assert (on == expected).all()
    assert truths[-1].pool_time_s == pytest.approx(on.sum() * world.control_dt_s)
    assert 1.0 < truths[-1].pool_time_s < 6.0
    assert min(t.friction for t in truths) == pytest.approx(0.15)
    assert truths[0].friction == pytest.approx(1.0)


def test_goals_switch_one_after_another_on_arrival() -> None:
    world = World(_spec(goals=((0.3, 0.0), (0.9, 0.0))), camera=None)
    world.reset()
    assert world.goal_index == 0
    truth = world.step((0.0, 0.0, 0.0))  # already within 0.5 m of the first goal
    assert truth.arrived and truth.goals_reached == 1 and world.goal_index == 1
    np.testing.assert_allclose(world.goal_xy, (0.9, 0.0))
    arrivals = [world.step((0.5, 0.0, 0.0)).arrived for _ in range(100)]
    assert sum(arrivals) == 1 and world.done and world.truth.goals_reached == 2


def test_path_length_matches_the_travelled_distance() -> None:
    world = World(_spec(), camera=None)
    world.reset()
    start = world.base_xy()
    for _ in range(100):
        truth = world.step((0.5, 0.0, 0.0))
    straight = float(np.hypot(*(world.base_xy() - start)))
    assert straight > 0.5
    assert straight <= truth.path_length_m < 1.2 * straight
    assert truth.time_s == pytest.approx(100 * world.control_dt_s)


def test_world_step_matches_the_controllers_own_step() -> None:
    """World.step ticks physics itself; it must advance exactly like TrotController.step."""
    world = World(_spec(), camera=None)
    world.reset()
    twin = mujoco.MjData(world.model)
    mujoco.mj_copyData(twin, world.model, world.data)
    ctrl = TrotController(world.model)
    ctrl.reset(twin)
    ctrl.phase = world.controller.phase
    for k in range(30):
        command = (0.4, 0.1 * np.sin(k / 5), 0.3)
        world.step(command)
        ctrl.step(twin, command)
    np.testing.assert_allclose(world.data.qpos, twin.qpos, atol=1e-9)
    assert world.controller.gait_phase == pytest.approx(ctrl.gait_phase)
