"""Gymnasium conventions of the planner env: registration, normalised actions, render modes, checker, seeding."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import travdata.sim  # noqa: F401  (registers travdata/Planner-v0)
from travdata.errors import ConfigError
from travdata.sim.camera import CameraConfig, ChaseViewConfig
from travdata.sim.planner_env import RENDER_MODES, PlannerEnv, PlannerEnvConfig
from travdata.sim.scene import Obstacle, Pool, SceneSpec
from travdata.sim.view import TopDownMap

SMALL = CameraConfig(width=16, height=12)
SPEC = SceneSpec(
    name="constructed",
    seed=0,
    goal_seed=0,
    arena_half_m=6.0,
    start=(0.0, 0.0, 0.0),
    goals=((3.0, 1.0), (-2.0, 3.0)),
    pools=(Pool("disk", 1.5, -2.0, 0.0, (0.8,), 0.1),),
    obstacles=(Obstacle("box", -2.0, -2.0, 0.0, (0.4, 0.4, 0.5)),),
)


def _make(**kw: object) -> gym.Env:
    return gym.make("travdata/Planner-v0", scene=SPEC, camera=SMALL, **kw)


def test_gym_make_gives_a_registered_env_with_its_spec() -> None:
    env = _make()
    assert env.spec is not None and env.spec.id == "travdata/Planner-v0"
    assert env.unwrapped.spec is not None and isinstance(env.unwrapped, PlannerEnv)
    assert env.unwrapped.config.camera == SMALL and env.unwrapped.scene == SPEC


def test_preset_scene_by_name_and_config_fields_as_keywords() -> None:
    env = gym.make("travdata/Planner-v0", scene="sparse", camera=SMALL, n_rgb=0, n_depth=2)
    obs, _ = env.reset(seed=0)
    assert env.unwrapped.scene.name == "sparse" and set(obs) == {"depth", "velocity", "prev_action", "goal"}
    assert obs["depth"].shape == (2, 12, 16)


def test_unknown_keyword_is_refused_with_the_valid_ones() -> None:
    with pytest.raises(ConfigError, match=r"unknown option\(s\) \['n_colour'\].*'n_rgb'"):
        gym.make("travdata/Planner-v0", scene=SPEC, n_colour=1)


def test_importing_travdata_sim_registers_without_loading_mujoco() -> None:
    code = (
        "import sys, gymnasium\n"
        "import travdata.sim\n"
        "assert 'travdata/Planner-v0' in gymnasium.registry\n"
        "heavy = [m for m in ('mujoco', 'torch', 'travdata.sim.planner_env') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_registered_action_space_is_normalised_and_the_default_stays_physical() -> None:
    assert _make().action_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    native = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=SPEC)
    np.testing.assert_array_equal(native.action_space.high, np.float32([0.2, 0.15, 0.4]))
    assert native.action_space == native.physical_action_space


@pytest.mark.parametrize(
    ("normalised", "physical"),
    [([1.0, 1.0, 1.0], [0.2, 0.15, 0.4]), ([-1.0, 0.0, 0.5], [-0.2, 0.0, 0.2]), ([3.0, -7.0, 0.0], [0.2, -0.15, 0.0])],
)
def test_normalised_action_maps_affinely_onto_the_physical_bounds(normalised: list, physical: list) -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=SPEC, normalize_actions=True)
    np.testing.assert_allclose(env.to_command_change(np.array(normalised)), physical, atol=1e-12)


def test_a_step_with_action_one_equals_a_native_step_with_the_high_bound() -> None:
    norm = _make()
    native = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=SPEC)
    obs_n, _ = norm.reset(seed=3)
    obs_p, _ = native.reset(seed=3)
    for _ in range(3):
        obs_n, r_n, term_n, trunc_n, info_n = norm.step(np.ones(3, np.float32))
        obs_p, r_p, term_p, trunc_p, info_p = native.step(native.action_space.high)
        assert (r_n, term_n, trunc_n) == (r_p, term_p, trunc_p)
        np.testing.assert_array_equal(info_n["command"], info_p["command"])
        for key in obs_p:
            np.testing.assert_array_equal(obs_n[key], obs_p[key])
    np.testing.assert_allclose(info_p["command"], [0.6, 0.3, 1.0])  # vy and yaw rate reach COMMAND_HIGH


def test_render_without_a_mode_returns_none_and_warns() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=SPEC)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


@pytest.mark.parametrize(
    ("mode", "shape", "dtype"),
    [
        ("rgb_array", (12, 16, 3), np.uint8),
        ("depth_array", (12, 16), np.float32),
        ("rgb_array_topdown", (64, 64, 3), np.uint8),
        ("rgb_array_chase", (30, 40, 3), np.uint8),
    ],
)
def test_render_modes_give_their_frames(mode: str, shape: tuple, dtype: type) -> None:
    env = _make(render_mode=mode, topdown_size_px=64, chase_view=ChaseViewConfig(width=40, height=30))
    obs, _ = env.reset(seed=0)
    first = env.render()
    for _ in range(4):
        obs, *_ = env.step(np.array([1.0, 0.0, 1.0], np.float32))
    frame = env.render()
    assert frame.shape == shape and frame.dtype == dtype
    if mode == "rgb_array":
        np.testing.assert_array_equal(frame, obs["rgb"][-1])
    elif mode == "depth_array":
        np.testing.assert_array_equal(frame, obs["depth"][-1])
    else:
        assert not np.array_equal(frame, first)  # the robot moved and turned: the view follows


def test_topdown_map_draws_the_robot_where_it_stands() -> None:
    env = _make(render_mode="rgb_array_topdown", topdown_size_px=120)  # 0.1 m per pixel on the 12 m arena
    env.reset(seed=0)
    x, y = env.unwrapped.world.base_xy()
    image = env.render()
    row, col = int((6.0 - y) / 0.1), int((x + 6.0) / 0.1)
    assert image[row + 2, col].max() < 40  # the dark robot disk, beside its heading bar (start yaw 0: +x)
    assert image[100, 10].max() > 100  # grass far from it
    pool_row, pool_col = int((6.0 + 2.0) / 0.1), int((1.5 + 6.0) / 0.1)
    assert tuple(image[pool_row, pool_col]) == (148, 148, 153)  # POOL_RGBA


def test_topdown_map_draws_the_path_and_highlights_the_active_goal() -> None:
    topdown = TopDownMap(SPEC, size_px=120)
    image = topdown.frame(np.array([4.0, 4.0]), 0.0, np.array(SPEC.goals), 1, np.array([[-5.0, 4.5], [5.0, 4.5]]))
    trail_row = int((6.0 - 4.5) / 0.1)
    assert all(tuple(image[trail_row, c]) == (220, 30, 60) for c in range(15, 105, 10))  # a continuous line
    ring = image[int((6.0 - 3.0) / 0.1), int((-2.0 + 0.5 + 6.0) / 0.1)]  # on the 0.5 m circle round goal 2
    assert tuple(ring) == (250, 220, 40)


def test_chase_view_shows_the_robot_in_the_middle() -> None:
    env = _make(render_mode="rgb_array_chase", chase_view=ChaseViewConfig(width=80, height=60))
    env.reset(seed=0)
    world = env.unwrapped.world
    with_robot = env.render()
    empty_spot = np.array([0.0, 4.0, world.base_position()[2]])  # the same view of bare grass beside the start
    ground = env.unwrapped._chase.render(world.data, empty_spot, world.base_yaw())
    centre = (slice(25, 40), slice(30, 50))
    assert (with_robot[centre] != ground[centre]).any(axis=2).sum() >= 10  # the robot's pixels
    assert np.array_equal(with_robot[:5], ground[:5])  # the sky above it is the same


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"render_mode": "human_3d"}, "render_mode 'human_3d' unknown"),
        ({"render_mode": "rgb_array_topdown", "topdown_size_px": 8}, "top-down map size 8 px is too small"),
    ],
)
def test_render_options_are_refused_when_made(options: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=SPEC, **options)


def test_chase_view_config_is_checked_when_built() -> None:
    with pytest.raises(ConfigError, match="chase view needs 0 < fovy_deg < 180"):
        ChaseViewConfig(fovy_deg=0.0)


def test_metadata_lists_the_modes_and_the_planner_rate() -> None:
    assert PlannerEnv.metadata == {"render_modes": list(RENDER_MODES), "render_fps": 5.0}


def test_check_env_passes_with_only_the_unbounded_observation_warnings() -> None:
    env = _make(render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)  # also makes one env per render mode through env.spec
    messages = {str(w.message) for w in caught}
    # velocity, prev_action and goal have no hard physical bound, so their Boxes are unbounded
    assert all("infinity" in m for m in messages), messages


def test_reset_with_a_seed_repeats_the_first_observation_and_the_rollout() -> None:
    env = _make()
    actions = np.random.default_rng(0).uniform(-1, 1, (3, 3)).astype(np.float32)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=7)
        rewards = [env.step(a)[1] for a in actions]
        runs.append((obs, rewards))
    for key in runs[0][0]:
        np.testing.assert_array_equal(runs[0][0][key], runs[1][0][key])
    assert runs[0][1] == runs[1][1]


def test_a_seeded_reset_repeats_the_depth_noise_too() -> None:
    noisy = CameraConfig(width=16, height=12, depth_noise=0.05, depth_dropout=0.2, noise_seed=1)
    env = gym.make("travdata/Planner-v0", scene=SPEC, camera=noisy)
    first, _ = env.reset(seed=3)
    env.step(np.zeros(3, dtype=np.float32))  # draws noise for another frame
    again, _ = env.reset(seed=3)
    other, _ = env.reset(seed=4)
    depth = next(key for key in first if "depth" in key)
    np.testing.assert_array_equal(first[depth], again[depth])
    assert not np.array_equal(first[depth], other[depth])
