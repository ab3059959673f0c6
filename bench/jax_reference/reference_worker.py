"""Time the JAX reference learner (github.com/ikostrikov/rlpd) at bench/agents.py's sizes; prints one JSON line.

Runs inside the reference's own virtual environment (bench/jax_reference/build_venv.sh), with a checkout
of the reference on sys.path (--reference-src); it imports the reference and never copies it:

    /work/.jaxref-venv/bin/python bench/jax_reference/reference_worker.py --reference-src PATH --config RLPD

One learner call is the reference's jitted `update(batch, utd_ratio)` (utd_ratio critic steps, then one
actor and one temperature step), timed after compilation, synchronised with block_until_ready.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

OBS_DIM, ACTION_DIM, HIDDEN, BATCH = 72, 3, (256, 256), 256
"""The sizes of bench/agents.py (planner observation, action, networks, minibatch)."""
WINDOW_S = 0.25
"""CPU seconds of one timing window, as in bench/agents.py (the best window is the least disturbed rate)."""

CONFIGS = {
    # name: (SACLearner.create keyword arguments, UTD ratio); the same variants as bench/agents.py
    "RLPD": ({"num_qs": 10, "num_min_qs": 2, "critic_layer_norm": True}, 20),
    "DroQ": ({"num_qs": 2, "critic_layer_norm": True, "critic_dropout_rate": 0.01}, 20),
    "RLPD+dropout": ({"num_qs": 10, "num_min_qs": 2, "critic_layer_norm": True, "critic_dropout_rate": 0.01}, 20),
    "SAC": ({"num_qs": 2, "critic_layer_norm": False, "target_entropy": -float(ACTION_DIM)}, 1),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference-src", required=True, help="checkout of github.com/ikostrikov/rlpd")
    parser.add_argument("--config", choices=sorted(CONFIGS), required=True)
    parser.add_argument("--seconds", type=float, default=10.0, help="timing window after compilation")
    args = parser.parse_args()
    if not os.path.isfile(os.path.join(args.reference_src, "rlpd", "agents", "sac", "sac_learner.py")):
        print(f"reference_worker: {args.reference_src} holds no rlpd/agents/sac/sac_learner.py; "
              "pass a checkout of github.com/ikostrikov/rlpd", file=sys.stderr)  # fmt: skip
        sys.exit(2)
    sys.path.insert(0, os.path.abspath(args.reference_src))
    import gym  # the reference's own dependencies: only in its venv
    import jax
    import numpy as np
    import tensorflow_probability.substrates.jax  # noqa: F401  (the reference reads it as an attribute)
    from rlpd.agents.sac.sac_learner import SACLearner

    kwargs, utd = CONFIGS[args.config]
    obs_space = gym.spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    act_space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
    agent = SACLearner.create(0, obs_space, act_space, hidden_dims=HIDDEN, **kwargs)
    rng = np.random.default_rng(0)
    rows = BATCH * utd

    def batch() -> dict:
        f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
        return {
            "observations": f(rows, OBS_DIM), "actions": np.tanh(f(rows, ACTION_DIM)), "rewards": f(rows),
            "masks": np.ones(rows, np.float32), "next_observations": f(rows, OBS_DIM),
        }  # fmt: skip

    batches = [jax.device_put(batch()) for _ in range(4)]
    t0 = time.perf_counter()
    for i in range(5):  # the learner's pytree types settle after two calls: three compilations
        agent, info = agent.update(batches[i % 4], utd)
    jax.block_until_ready(info)
    compile_s = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    agent, info = agent.update(batches[0], utd)
    jax.block_until_ready(info)
    per_window = max(1, round(WINDOW_S / max(time.process_time() - c0, time.perf_counter() - t0, 1e-6)))
    calls, wall0, cpu0, best = 0, time.perf_counter(), time.process_time(), 0.0
    while time.perf_counter() - wall0 < args.seconds or calls == 0:
        w0 = time.process_time()
        for _ in range(per_window):
            agent, info = agent.update(batches[calls % 4], utd)
            calls += 1
        jax.block_until_ready(info)
        best = max(best, per_window * utd / max(time.process_time() - w0, 1e-9))
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    print(json.dumps({
        "impl": "jax-reference", "config": args.config, "steps_per_s": calls * utd / wall,
        "steps_per_cpu_s": calls * utd / cpu, "best_window_steps_per_cpu_s": best, "calls": calls,
        "compile_s": compile_s,
        "versions": {"jax": jax.__version__},
    }))  # fmt: skip


if __name__ == "__main__":
    main()
