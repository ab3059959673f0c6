"""Critic steps per second of the learners at the paper's sizes, against this machine's own matmul rate.

Sizes: 256x256 networks, batch 256, planner observation of 72 values (two 32-d image embeddings + 8 state
values), 3-d action. A "critic step" is one critic gradient step; an RLPD learner call at UTD 20 is 20 of
them plus one actor and one temperature step, and the rate below counts critic steps per second of calls.

Variants (issue 12's table): RLPD (10 critics, LayerNorm, 2 in the target, UTD 20), DroQ-style (2 critics,
dropout 0.01 + LayerNorm, UTD 20), RLPD + dropout (10 critics, UTD 20), SAC (2 critics, UTD 1), and on request
SAC+BC and BC. Every timing runs in a fresh process pinned with taskset (1 thread: core 1; 2 threads: cores 0
and 1), in rounds that alternate the variants so load from other jobs hits all alike; the median is shown,
and the best 0.25 s window per CPU second (on a shared machine the least disturbed rate).

The floor: FLOPs of one call's matrix multiplies (forward and backward of every critic, the target
subset, the actor on the next observations, and the actor step) divided by the GEMM rate measured here
on (10, 256, 256) batched products, with the same pinning and threads. "% floor" = measured / floor rate.

    .venv/bin/python bench/agents.py                          # 1 thread pinned and 2 threads
    .venv/bin/python bench/agents.py --threads 1 --rounds 3 --seconds 6
    .venv/bin/python bench/agents.py --baseline-src /tmp/old  # also time another checkout's travdata
    bench/jax_reference/compare.py                            # against the JAX reference (see its README)
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

OBS_DIM, ACTION_DIM, HIDDEN, BATCH = 72, 3, (256, 256), 256
VARIANTS = ("RLPD", "DroQ", "RLPD+dropout", "SAC", "SAC+BC", "BC")
DEFAULT_VARIANTS = "RLPD,DroQ,RLPD+dropout,SAC"
REPO = Path(__file__).resolve().parents[1]


def config_for(name: str, utd: int = 20):
    """The learner config of a variant at the bench sizes (import inside: a worker may use another tree)."""
    from travdata.eval.agents import BCConfig, rlpd, sac, sac_bc

    common = {"hidden_dims": HIDDEN, "batch_size": BATCH}
    return {
        "RLPD": lambda: rlpd(utd_ratio=utd, **common),
        "DroQ": lambda: rlpd(utd_ratio=utd, num_qs=2, num_min_qs=2, critic_dropout=0.01, **common),
        "RLPD+dropout": lambda: rlpd(utd_ratio=utd, critic_dropout=0.01, **common),
        "SAC": lambda: sac(**common),
        "SAC+BC": lambda: sac_bc(**common),
        "BC": lambda: BCConfig(**common),
    }[name]()


def mlp_macs(dims: tuple[int, ...], batch: int) -> tuple[int, int]:
    """(forward multiply-adds, input-gradient multiply-adds of all but the first layer) of an MLP."""
    fwd = sum(batch * i * o for i, o in itertools.pairwise(dims))
    return fwd, fwd - batch * dims[0] * dims[1]


def flops_per_call(name: str, utd: int = 20) -> tuple[float, int]:
    """(matmul FLOPs of one learner call, critic steps per call); 2 FLOPs per multiply-add."""
    cfg = config_for(name, utd)
    actor_dims = (OBS_DIM, *HIDDEN, 2 * ACTION_DIM)
    a_fwd, a_back = mlp_macs(actor_dims, BATCH)
    if name == "BC":
        return 2.0 * (a_fwd + a_fwd + a_back), 1  # forward, weight gradients, input gradients
    c_fwd, c_back = mlp_macs((OBS_DIM + ACTION_DIM, *HIDDEN, 1), BATCH)
    n, k = cfg.num_qs, cfg.num_min_qs
    critic_step = n * (c_fwd + c_fwd + c_back) + k * c_fwd + a_fwd  # online fwd+bwd, targets, next actions
    actor_step = (a_fwd + a_fwd + a_back) + n * (c_fwd + c_fwd)  # actor fwd+bwd, critics fwd + input grads
    return 2.0 * (cfg.utd_ratio * critic_step + actor_step), cfg.utd_ratio


def gemm_gflops(seconds: float) -> dict[str, float]:
    """fp32 GFLOP/s of (10, 256, 256) x (10, 256, 256) batched products, per wall and per CPU second.

    Best of 5 windows; on a shared machine the per-CPU-second rate is the steadier one (time slices lost
    to other jobs do not count against it).
    """
    a, b = torch.randn(10, 256, 256), torch.randn(10, 256, 256)
    out = torch.empty(10, 256, 256)
    torch.bmm(a, b, out=out)
    flop = 2 * 10 * 256**3
    best = {"gflops": 0.0, "gflops_cpu": 0.0}
    for _ in range(5):
        n, t0, c0 = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - t0 < seconds / 5 or n == 0:
            torch.bmm(a, b, out=out)
            n += 1
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best["gflops"] = max(best["gflops"], n * flop / wall / 1e9)
        best["gflops_cpu"] = max(best["gflops_cpu"], n * flop / cpu / 1e9)
    return best


def sampler_for(config, device: str):
    """Two buffers of 5000 random transitions mixed at the config's offline ratio."""
    from travdata.eval.agents import MixedSampler, ReplayBuffer

    rng = np.random.default_rng(0)
    n = 5000
    bufs = []
    for _ in range(2):
        buf = ReplayBuffer(OBS_DIM, ACTION_DIM, n)
        f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
        buf.add_many(f(n, OBS_DIM), np.tanh(f(n, ACTION_DIM)), f(n), f(n, OBS_DIM), np.zeros(n, np.float32))
        bufs.append(buf)
    ratio = getattr(config, "offline_ratio", 1.0)
    return MixedSampler(bufs[0], bufs[1] if ratio < 1 else None, ratio, seed=0, device=device)


def worker(name: str, seconds: float, device: str, compile_networks: bool, utd: int) -> dict:
    """Time one variant in this process: critic steps per wall second and per CPU second."""
    from travdata.eval.agents import make_learner

    cfg = config_for(name, utd)
    steps = getattr(cfg, "utd_ratio", 1)
    sampler = sampler_for(cfg, device)
    batches = [sampler.sample_updates(cfg.batch_size, steps) for _ in range(4)]
    kwargs = {"compile_networks": True} if compile_networks else {}
    learner = make_learner(cfg, OBS_DIM, ACTION_DIM, device, **kwargs)
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    t0 = time.perf_counter()
    for i in range(3):  # warm-up (and compilation)
        learner.update(batches[i % 4])
    sync()
    warm = time.perf_counter() - t0
    per_window = window_calls(warm / 3)
    calls, wall0, cpu0, best = 0, time.perf_counter(), time.process_time(), 0.0
    while time.perf_counter() - wall0 < seconds or calls == 0:
        c0 = time.process_time()
        for _ in range(per_window):
            learner.update(batches[calls % 4])
            calls += 1
        sync()
        best = max(best, per_window * steps / max(time.process_time() - c0, 1e-9))
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    import travdata

    return {"impl": "travdata", "config": name, "steps_per_s": calls * steps / wall,
            "steps_per_cpu_s": calls * steps / cpu, "best_window_steps_per_cpu_s": best, "calls": calls,
            "warm_s": warm, "src": str(Path(travdata.__file__).parent)}  # fmt: skip


WINDOW_S = 0.25
"""CPU seconds of one timing window: the best window is the rate least disturbed by other jobs."""


def window_calls(call_s: float) -> int:
    """Calls per timing window for calls of about `call_s` seconds (at least one)."""
    return max(1, round(WINDOW_S / max(call_s, 1e-6)))


def cores_for(threads: int) -> str:
    """The cores a run with `threads` threads is pinned to (core 1 alone for one thread)."""
    return "1" if threads == 1 else ",".join(str(c) for c in range(threads))


def run_pinned(cmd: list[str], threads: int, env: dict[str, str] | None = None, timeout: float = 900) -> dict:
    """Run `cmd` pinned to cores_for(threads); its last stdout line is JSON, returned as a dict."""
    full_env = {**os.environ, "OMP_NUM_THREADS": str(threads), **(env or {})}
    out = subprocess.run(
        ["taskset", "-c", cores_for(threads), *cmd],
        capture_output=True, text=True, env=full_env, timeout=timeout, check=False,
    )  # fmt: skip
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if out.returncode != 0 or not lines:
        raise RuntimeError(f"{' '.join(cmd)} failed ({out.returncode}): {out.stderr.strip()[-2000:]}")
    return json.loads(lines[-1])


def worker_cmd(args: argparse.Namespace, name: str, threads: int, what: str = "learner") -> list[str]:
    """The command line of one pinned timing process of this script."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", what, "--threads", str(threads)]
    cmd += ["--seconds", str(args.seconds), "--device", args.device, "--utd", str(args.utd), "--learners", name]
    return [*cmd, "--compile"] if args.compile else cmd


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().strip()
    except OSError:
        return "n/a"


def floor_rate(name: str, gflops: float, utd: int) -> float:
    """Critic steps per second if every matmul ran at the measured GEMM rate and nothing else cost time."""
    flops, steps = flops_per_call(name, utd)
    return steps * gflops * 1e9 / flops


def report_line(name: str, runs: dict[str, list[dict]], gemm: dict[str, float], utd: int) -> str:
    """One variant's medians per implementation, % of the floor (wall and CPU) and the ratio of the first two."""
    floor, floor_cpu = floor_rate(name, gemm["gflops"], utd), floor_rate(name, gemm["gflops_cpu"], utd)
    line = f"{name:13s} floor {floor:6.1f} ({floor_cpu:6.1f} per CPU-s) |"
    medians = {}
    for impl, rs in runs.items():
        wall = statistics.median(r["steps_per_s"] for r in rs)
        cpu = statistics.median(r["steps_per_cpu_s"] for r in rs)
        best = max(r.get("best_window_steps_per_cpu_s", 0.0) for r in rs)
        medians[impl] = (wall, cpu, best)
        line += f" {impl} {wall:6.1f} steps/s ({cpu:6.1f} per CPU-s, best window {best:6.1f})"
        line += f" {100 * wall / floor:3.0f}% ({100 * cpu / floor_cpu:3.0f}% per CPU-s) of floor |"
    if len(medians) > 1:
        (a, ac, ab), (b, bc, bb) = list(medians.values())[:2]
        line += f" {'/'.join(list(medians)[:2])} {a / b:.2f}x ({ac / bc:.2f}x per CPU-s"
        line += f", {ab / bb:.2f}x best windows)" if ab and bb else ")"
    return line


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts (default: 1,2)")
    parser.add_argument("--seconds", type=float, default=8.0, help="timing window of one round")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds per variant")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--utd", type=int, default=20, help="UTD ratio of the RLPD/DroQ variants")
    parser.add_argument("--learners", default=DEFAULT_VARIANTS, help=f"comma-separated subset of {VARIANTS}")
    parser.add_argument("--compile", action="store_true", help="wrap the networks in torch.compile")
    parser.add_argument("--baseline-src", help="another travdata source tree to time alongside (PYTHONPATH)")
    parser.add_argument("--worker", choices=("learner", "gemm"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    names = args.learners.split(",")
    unknown = sorted(set(names) - set(VARIANTS))
    if unknown:
        parser.error(f"unknown learners {unknown}; choose from {list(VARIANTS)}")
    if args.worker:
        torch.set_num_threads(int(args.threads))
        if args.worker == "gemm":
            print(json.dumps(gemm_gflops(args.seconds)))
        else:
            print(json.dumps(worker(names[0], args.seconds, args.device, args.compile, args.utd)))
        return
    print(f"# torch {torch.__version__}, {platform.processor() or platform.machine()}, device {args.device}, "
          f"sizes {HIDDEN} batch {BATCH} obs {OBS_DIM} act {ACTION_DIM}; loadavg {loadavg()}")  # fmt: skip
    for threads in (int(t) for t in args.threads.split(",")):
        gemm = run_pinned(worker_cmd(args, names[0], threads, "gemm"), threads)
        print(f"## {threads} thread(s), cores {cores_for(threads)}: GEMM {gemm['gflops']:.0f} GFLOP/s "
              f"({gemm['gflops_cpu']:.0f} per CPU-s)", flush=True)  # fmt: skip
        impls = {"travdata": None} | ({"baseline": args.baseline_src} if args.baseline_src else {})
        results: dict[tuple[str, str], list[dict]] = {}
        for _ in range(args.rounds):
            for name in names:
                for impl, src in impls.items():
                    env = {"PYTHONPATH": src} if src else None
                    run = run_pinned(worker_cmd(args, name, threads), threads, env)
                    results.setdefault((name, impl), []).append(run)
        for name in names:
            print(report_line(name, {impl: results[(name, impl)] for impl in impls}, gemm, args.utd), flush=True)
    print(f"# loadavg at the end {loadavg()}")


if __name__ == "__main__":
    main()
