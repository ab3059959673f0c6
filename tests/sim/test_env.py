"""The 5 Hz planner environment: spaces, action clamping, reward terms recomputed from info, encoders."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.sim.camera import CameraConfig
from travdata.sim.controller import COMMAND_HIGH
from travdata.sim.planner_env import STAGE2_WEIGHTS, PlannerEnv, PlannerEnvConfig, RewardWeights, pool_oracle_cost
from travdata.sim.scene import Obstacle, Pool, SceneSpec

SMALL = CameraConfig(width=32, height=24)


def _spec(**kw: object) -> SceneSpec:
    base: dict[str, object] = dict(
        name="constructed", seed=0, goal_seed=0, arena_half_m=6.0, start=(0.0, 0.0, 0.0), goals=((3.0, 1.0),)
    )
    base.update(kw)
    return SceneSpec(**base)  # type: ignore[arg-type]


def _expected_reward(info: dict, weights: RewardWeights, terrain_cost: float) -> float:
    """The paper's reward recomputed from info by hand (pose at both ends of the step, goal at its start)."""
    x = np.asarray(info["x"])
    v_xy = (np.asarray(info["xy"]) - x) / info["dt_s"]
    r_goal = float(v_xy @ (np.asarray(info["goal_xy"]) - x)) + 10.0 * info["arrived_any"]
    return (
        weights.goal * r_goal
        + weights.fov * info["v_x"]
        - weights.collision * float(info["collided_any"])
        - weights.terrain * terrain_cost
    )


def test_observation_matches_its_space() -> None:
    env = PlannerEnv(PlannerEnvConfig(scene="sparse", camera=SMALL, n_depth=3, n_rgb=2))
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert obs["depth"].shape == (3, 24, 32) and obs["rgb"].shape == (2, 24, 32, 3)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert info["goals_reached"] == 0 and "pool_time_s" in info


@pytest.mark.parametrize(("terrain", "weights"), [(False, STAGE2_WEIGHTS), (True, RewardWeights())])
def test_reward_equals_terms_recomputed_from_info(terrain: bool, weights: RewardWeights) -> None:
    spec = _spec(
        pools=(Pool("disk", 1.2, 0.3, 0.0, (0.7,), 0.15),), obstacles=(Obstacle("box", 2.0, -1.0, 0, (0.3, 0.3, 0.5)),)
    )
    cost = pool_oracle_cost if terrain else None
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL, weights=weights), scene=spec, terrain_cost=cost)
    env.reset(seed=0)
    saw_pool = False
    on_pool = False  # T is the cost of the state the step starts from
    for _ in range(25):
        t_cost = (1.0 if on_pool else 0.0) if terrain else 0.0
        _obs, reward, terminated, _trunc, info = env.step(np.array([0.2, 0.0, 0.0]))
        on_pool = info["on_pool"]
        saw_pool |= on_pool
        assert reward == pytest.approx(_expected_reward(info, env.config.weights, t_cost), abs=1e-9)
        assert info["reward_terms"]["terrain"] == -t_cost
        if terminated:
            break
    assert saw_pool


def test_default_weights_are_the_papers_stage_3_4_weights_without_collisions() -> None:
    w = PlannerEnvConfig().weights
    assert (w.goal, w.fov, w.terrain, w.collision, w.arrive_bonus) == (0.2, 0.02, 0.5, 0.0, 10.0)
    assert (STAGE2_WEIGHTS.terrain, STAGE2_WEIGHTS.collision) == (0.0, 1.0)


def test_arrival_bonus_and_termination_after_the_last_goal() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=_spec(goals=((0.3, 0.0),)))
    env.reset(seed=0)
    _obs, reward, terminated, truncated, info = env.step(np.zeros(3))
    assert info["arrived_any"] and terminated and not truncated
    assert info["reward_terms"]["goal"] > 9.0  # the bonus plus a small velocity term
    assert info["dt_s"] == pytest.approx(0.2)  # the step runs its full 1/5 s after the last arrival
    assert reward == pytest.approx(_expected_reward(info, env.config.weights, 0.0), abs=1e-9)


@pytest.mark.parametrize(("weights", "penalty"), [(STAGE2_WEIGHTS, 1.0), (RewardWeights(), 0.0)])
def test_collision_term_is_negative_when_walking_into_a_box(weights: RewardWeights, penalty: float) -> None:
    env = PlannerEnv(
        PlannerEnvConfig(camera=SMALL, weights=weights),
        scene=_spec(obstacles=(Obstacle("box", 1.0, 0.0, 0.0, (0.3, 0.8, 0.6)),)),
    )
    env.reset(seed=0)
    steps = [env.step(np.array([0.2, 0.0, 0.0])) for _ in range(20)]
    terms = [s[4]["reward_terms"]["collision"] for s in steps]
    assert min(terms) == -1.0 and terms[0] == 0.0
    hit = terms.index(-1.0)
    assert steps[hit][1] == pytest.approx(_expected_reward(steps[hit][4], weights, 0.0), abs=1e-9)
    assert weights.collision == penalty


def test_actions_are_clamped_to_the_delta_and_command_bounds() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL, max_delta=(0.2, 0.15, 0.4)), scene=_spec())
    env.reset(seed=0)
    _obs, _r, _term, _trunc, info = env.step(np.array([5.0, -5.0, 5.0]))
    np.testing.assert_allclose(info["action"], (0.2, -0.15, 0.4))
    for _ in range(5):
        obs, _r, _term, _trunc, info = env.step(np.array([5.0, 0.0, 5.0]))
    np.testing.assert_allclose(info["command"][[0, 2]], COMMAND_HIGH[[0, 2]])
    np.testing.assert_allclose(obs["prev_action"], info["action"], atol=1e-6)
    assert info["action"][0] == pytest.approx(0.0)


def test_goal_vector_is_in_the_body_frame() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=_spec(start=(0.0, 0.0, np.pi / 2), goals=((0.0, 3.0),)))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["goal"], (3.0, 0.0), atol=0.05)


class _MeanPool:
    """A toy encoder: per-frame mean over 4 horizontal bands."""

    def output_shape(self, input_shape: tuple[int, ...]) -> tuple[int, ...]:
        return (input_shape[0], 4)

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        f = frames.astype(np.float32).reshape(frames.shape[0], 4, -1)
        return f.mean(axis=2)


def test_pluggable_encoders_replace_frames_with_embeddings() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), depth_encoder=_MeanPool(), rgb_encoder=_MeanPool(), scene=_spec())
    obs, _ = env.reset(seed=0)
    assert obs["depth"].shape == (4, 4) and obs["rgb"].shape == (1, 4)
    assert env.observation_space.contains(obs)


def test_passes_gymnasiums_env_checker() -> None:
    from gymnasium.utils.env_checker import check_env

    config = PlannerEnvConfig(scene="sparse", camera=CameraConfig(width=16, height=12))
    env = PlannerEnv(config, render_mode="rgb_array")
    check_env(env)  # raises on API violations, incl. non-deterministic resets; tests/sim/test_gym_api.py: gym.make


def test_reset_can_set_the_goals_and_they_stay_for_later_episodes() -> None:
    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=_spec(goals=((3.0, 1.0),)))
    obs, info = env.reset(seed=0, options={"goals": [[0.0, -2.0], [4.0, 4.0]]})
    np.testing.assert_allclose(info["goal_xy"], (0.0, -2.0))
    np.testing.assert_allclose(obs["goal"], (0.0, -2.0), atol=0.05)  # start yaw 0: body frame = world frame
    _, info = env.reset(seed=1)
    np.testing.assert_allclose(info["goal_xy"], (0.0, -2.0))


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"goals": []}, "non-empty list of [x, y]"),
        ({"goals": [[1.0, 2.0, 3.0]]}, "got shape (1, 3)"),
        ({"goals": [[9.0, 0.0]]}, "inside the arena (|x|, |y| <= 6 m)"),
        ({"goals": [[float("nan"), 0.0]]}, "inside the arena"),
        ({"goals": [[1.0, 0.0]], "goal_index": 1}, "either 'goal_index' or 'goals'"),
    ],
)
def test_reset_refuses_goals_it_cannot_use(options: dict, message: str) -> None:
    from travdata.errors import ConfigError

    env = PlannerEnv(PlannerEnvConfig(camera=SMALL), scene=_spec())
    with pytest.raises(ConfigError) as err:
        env.reset(seed=0, options=options)
    assert message in str(err.value)
