"""Time `travdata benchmark methods` stage by stage: python bench/benchmark.py [--profile quick] [--out DIR].

Runs (or resumes) the benchmark and prints the seconds of every stage and run from their markers, the wall
time and the load average (the machine may be shared, so the load belongs next to every figure).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--profile", default="quick")
    parser.add_argument("--study", default="methods")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--out", type=Path, default=Path("runs/bench_benchmark"))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    os.environ.setdefault("TQDM_DISABLE", "1")
    import torch

    from travdata.eval.benchmark import BenchmarkConfig, get_profile, run_benchmark

    torch.set_num_threads(1)
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    doc = run_benchmark(
        BenchmarkConfig(
            out=args.out, profile=get_profile(args.profile), study=args.study, seeds=args.seeds, workers=args.workers
        )
    )
    wall = time.perf_counter() - t0
    print(f"profile {args.profile}, study {args.study}, {args.seeds} seed(s), {os.cpu_count()} CPUs")
    for marker in sorted((args.out / "stages").glob("*/stage.json")):
        m = json.loads(marker.read_text())
        print(f"  stage {marker.parent.name:<40} {m['seconds']:7.1f} s")
    for run in doc["runs"]:
        print(f"  run   {run['run_id']:<40} {run['seconds']:7.1f} s")
    print(f"wall {wall:.1f} s ({wall / 60:.1f} min); load average before {load0}, after {os.getloadavg()}")


if __name__ == "__main__":
    main()
