"""The locomotion reward: foot slip counts only feet on the ground, and pools cost a clear share of the return."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.sim.locomotion_reward import TERMS, LocomotionRewardConfig, reward_terms, total_reward
from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts
from travdata.sim.scene import GRASS_FRICTION, POOL_FRICTION_RANGE


def _terms(contact: list[bool], foot_velocity: np.ndarray) -> dict[str, np.ndarray]:
    return reward_terms(
        velocity=np.array([0.5, 0.0, 0.0]),
        angular_velocity=np.zeros(3),
        projected_gravity=np.array([0.0, 0.0, -1.0]),
        command=np.array([0.5, 0.0, 0.0]),
        joint_velocity=np.zeros(12),
        joint_acceleration=np.zeros(12),
        contact=np.array(contact),
        scheduled_stance=np.array(contact),
        foot_velocity=foot_velocity,
    )


def test_foot_slip_sums_squared_speeds_of_feet_in_contact_only() -> None:
    feet = np.array([[0.3, 0.4], [1.0, 0.0], [0.0, 0.0], [2.0, 2.0]])
    terms = _terms([True, True, True, False], feet)
    assert terms["foot_slip"] == pytest.approx(0.25 + 1.0)  # the swinging foot's 8 (m/s)^2 is not slip
    assert _terms([True] * 4, np.zeros((4, 2)))["foot_slip"] == 0.0


def test_slip_lowers_the_reward_by_its_weight() -> None:
    cfg = LocomotionRewardConfig()
    still = total_reward(_terms([True] * 4, np.zeros((4, 2))), cfg)
    sliding = total_reward(_terms([True] * 4, np.full((4, 2), 0.5)), cfg)
    assert sliding - still == pytest.approx(cfg.foot_slip * cfg.dt_s * 4 * 0.5)
    assert "foot_slip" in TERMS


def _reward_per_s(friction: float) -> float:
    cfg = RolloutConfig(n_episodes=3, episode_s=4.0, frictions=((friction, friction),), friction_switch_prob=0.0)
    data = collect_locomotion_rollouts(cfg)
    assert not data.terminated.any()  # no falls, even on the slipperiest pool
    return float(data.reward.mean() / cfg.reward.dt_s)


def test_pool_ground_costs_a_clear_share_of_the_locomotion_reward() -> None:
    grass = _reward_per_s(GRASS_FRICTION)
    pools = [_reward_per_s(mu) for mu in POOL_FRICTION_RANGE]
    assert all(p < 0.6 * grass for p in pools)  # same seeds, only the ground differs
