"""How much the trot, its locomotion reward and the critic V^c feel low friction: one row per friction.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/friction_sweep.py [--episodes 6] [--critic FILE]``. For each
friction, seeded rollouts (`travdata.sim.rollout`, random commands, no friction switch, no pushes) give the
mean locomotion reward per second, each term's share of it, foot slip, falls and the critic's mean V; the
same seeds are used at every friction, so the rows differ only by the ground. Tracking error per friction
comes from ``travdata sim track``. Numbers go to stdout (and ``--json``); nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def sweep(frictions: list[float], episodes: int, episode_s: float, critic_path: Path | None, seed: int) -> list[dict]:
    """One dict per friction: reward per second (total and per term), slip, falls, mean V, mean return."""
    from travdata.sim.critic import load_builtin_critic, load_critic
    from travdata.sim.locomotion_reward import TERMS
    from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts

    critic = load_critic(critic_path) if critic_path else load_builtin_critic()
    rows = []
    for mu in frictions:
        cfg = RolloutConfig(
            n_episodes=episodes, episode_s=episode_s, frictions=((mu, mu),), friction_switch_prob=0.0, seed=seed
        )
        data = collect_locomotion_rollouts(cfg)
        weights = cfg.reward.weights()
        per_s = 1.0 / cfg.reward.dt_s
        values = critic.values(data.critic_obs)
        rows.append(
            {
                "friction": mu,
                "steps": data.n_steps,
                "falls": int(data.terminated.sum()),
                "reward_per_s": float(data.reward.mean() * per_s),
                "terms_per_s": {k: float(weights[k] * data.reward_terms[k].mean() * per_s) for k in TERMS},
                "lin_rmse_m_s": float(np.sqrt(np.mean(np.sum((data.velocity[:, :2] - data.command[:, :2]) ** 2, 1)))),
                "slip_term": float(data.reward_terms["foot_slip"].mean()),
                "mean_v": float(values.mean()),
                "mean_return": float(data.discounted_returns(0.99, values=values).mean()),
            }
        )
    return rows


def main() -> None:
    """Print the sweep."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frictions", default="1.0,0.6,0.3,0.2,0.1,0.075,0.05")
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--episode-seconds", type=float, default=8.0)
    parser.add_argument("--critic", type=Path, default=None, help="Critic file (default: the shipped one).")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    rows = sweep(
        [float(v) for v in args.frictions.split(",")], args.episodes, args.episode_seconds, args.critic, args.seed
    )
    print("friction  reward/s  return   mean V  lin RMSE  slip term  falls  | largest term changes (per s)")
    base = rows[0]["terms_per_s"]
    for r in rows:
        diffs = sorted(((r["terms_per_s"][k] - base[k], k) for k in base), key=lambda d: abs(d[0]), reverse=True)
        top = ", ".join(f"{k} {d:+.2f}" for d, k in diffs[:3])
        print(
            f"{r['friction']:8.3f}  {r['reward_per_s']:8.3f}  {r['mean_return']:6.3f}  {r['mean_v']:7.3f}  "
            f"{r['lin_rmse_m_s']:8.3f}  {r['slip_term']:9.3f}  {r['falls']:5d}  | {top}"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
