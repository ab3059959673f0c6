"""Time the locomotion stack on one core: physics, the 50 Hz trot, rollouts with critic inputs, critic inference.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/locomotion.py [--seconds 20] [--track]``. ``--track`` also
prints the tracking summary of `travdata sim track` (flat vs slippery). Numbers go to stdout; nothing is
asserted (timings vary with the machine and its load).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np


def _physics_steps_per_s(seconds: float) -> float:
    from travdata.sim import robot as R

    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    n = round(seconds / model.opt.timestep)
    start = time.perf_counter()
    mujoco.mj_step(model, data, nstep=n)
    return n / (time.perf_counter() - start)


def _control_steps_per_s(seconds: float) -> float:
    from travdata.sim import robot as R
    from travdata.sim.controller import TrotController

    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    ctrl = TrotController(model)
    ctrl.reset(data)
    n = round(seconds / ctrl.control_dt_s)
    start = time.perf_counter()
    for _ in range(n):
        ctrl.step(data, (0.5, 0.1, 0.3))
    return n / (time.perf_counter() - start)


def _rollout_steps_per_s(seconds: float) -> float:
    from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts

    start = time.perf_counter()
    rollouts = collect_locomotion_rollouts(RolloutConfig(n_episodes=2, episode_s=seconds / 2, seed=0))
    return rollouts.n_steps / (time.perf_counter() - start)


def _critic_rows_per_s() -> float:
    import torch

    from travdata.sim.critic import CRITIC_INPUT_SIZE, load_builtin_critic

    critic = load_builtin_critic()
    obs = np.random.default_rng(0).normal(size=(4096, CRITIC_INPUT_SIZE)).astype(np.float32)
    with torch.no_grad():
        critic.values(obs)
        start = time.perf_counter()
        for _ in range(10):
            critic.values(obs)
    return 10 * obs.shape[0] / (time.perf_counter() - start)


def main() -> None:
    """Print the timings."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=20.0, help="Simulated seconds per timing.")
    parser.add_argument("--track", action="store_true", help="Also print the tracking summary.")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    print(f"physics steps/s (2 ms, robot alone):      {_physics_steps_per_s(args.seconds):10.0f}")
    ctrl = _control_steps_per_s(args.seconds)
    print(f"control steps/s (50 Hz trot + physics):   {ctrl:10.0f}  ({ctrl * 0.02:.0f}x real time)")
    print(f"rollout steps/s (+ reward, critic input): {_rollout_steps_per_s(args.seconds):10.0f}")
    print(f"critic rows/s (batch 4096, 1 thread):     {_critic_rows_per_s():10.0f}")
    if args.track:
        from travdata.sim.tracking import tracking_report

        for mu, (summary, _) in tracking_report().items():
            print(
                f"tracking friction {mu:g}: lin RMSE {summary.lin_rmse_m_s:.3f} m/s "
                f"(worst {summary.worst_lin_rmse_m_s:.3f}), yaw RMSE {summary.yaw_rmse_rad_s:.3f} rad/s, "
                f"shake {summary.shake_rad_s:.3f} rad/s, slip {summary.slip_m_s:.3f} m/s, falls {summary.falls}"
            )


if __name__ == "__main__":
    main()
