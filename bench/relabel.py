"""Time MC-dropout inference of V_terrain: naive n passes, trunk-once, closed form, vs one plain forward pass.

    .venv/bin/python bench/relabel.py [--frames 20000] [--passes 20] [--hidden 512 256 128] [--threads 1]

All modes run on the same frames through the same network (a legged_gym-sized 47-512-256-128-1 ELU critic by
default, dropout 0.1 before the output layer). The floor is one deterministic forward pass; the targets are
trunk-once within 2x of it and the closed form within 1.2x. Each figure is the best of --repeats interleaved runs.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from travdata.label.mc_dropout import mc_dropout, plain_forward
from travdata.label.network import mlp_init


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--passes", type=int, default=20)
    parser.add_argument("--hidden", type=int, nargs="+", default=[512, 256, 128])
    parser.add_argument("--dropout", type=float, default=0.1)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=8192)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    net = mlp_init((47, *args.hidden, 1), "elu", args.dropout, seed=0)
    x = np.random.default_rng(0).normal(size=(args.frames, 47)).astype(np.float32)
    runs = {
        "plain forward (floor)": lambda: plain_forward(net, x, args.batch),
        f"naive n={args.passes}": lambda: mc_dropout(net, x, "naive", args.passes, batch_size=args.batch),
        f"trunk-once n={args.passes}": lambda: mc_dropout(net, x, "trunk_once", args.passes, batch_size=args.batch),
        f"trunk-shared n={args.passes}": lambda: mc_dropout(net, x, "trunk_shared", args.passes, batch_size=args.batch),
        "closed form (n -> inf)": lambda: mc_dropout(net, x, "closed_form", batch_size=args.batch),
    }
    for fn in runs.values():  # warm-up
        fn()
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(args.repeats):  # interleaved, so a busy spell on a shared machine hits every mode alike
        for name, fn in runs.items():
            best[name] = min(best[name], _time(fn))
    floor = best["plain forward (floor)"]
    print(
        f"critic 47-{'-'.join(map(str, args.hidden))}-1, p={args.dropout}, {args.frames} frames, "
        f"{args.threads} thread(s), torch {torch.__version__}"
    )
    print(f"{'mode':<26}{'frames/s':>12}{'x floor':>10}")
    for name, seconds in best.items():
        print(f"{name:<26}{args.frames / seconds:>12.0f}{seconds / floor:>10.2f}")


if __name__ == "__main__":
    main()
