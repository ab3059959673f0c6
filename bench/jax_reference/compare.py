"""travdata's learners against the JAX reference (ikostrikov/rlpd), interleaved, same threads and cores.

Each round runs one travdata worker (bench/agents.py) and one reference worker (reference_worker.py, in the
reference's own venv), each a fresh process pinned with taskset to the same cores, timed after warm-up and
JIT compilation. Prints per variant the median critic steps/s of both, the ratio, and both as a share of the
floor set by this machine's measured GEMM rate (see bench/agents.py). Setup and pinned versions: README.md.

    .venv/bin/python bench/jax_reference/compare.py --reference-src /path/to/rlpd
    .venv/bin/python bench/jax_reference/compare.py --reference-src /path/to/rlpd --threads 1 --learners RLPD
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # bench/ is a folder of scripts, not a package

import agents  # noqa: E402  (bench/agents.py)

REFERENCE_VARIANTS = ("RLPD", "DroQ", "RLPD+dropout", "SAC")
"""The variants reference_worker.py knows (the reference has no BC learner)."""
ONE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
"""XLA's flags for one thread (it still runs helper threads: pinning is what makes it one core)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--reference-src", required=True, help="checkout of github.com/ikostrikov/rlpd (README)")
    parser.add_argument("--venv", default="/work/.jaxref-venv", help="the reference's venv (build_venv.sh)")
    parser.add_argument("--threads", default="1,2")
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--learners", default=",".join(REFERENCE_VARIANTS))
    args = parser.parse_args()
    names = args.learners.split(",")
    unknown = sorted(set(names) - set(REFERENCE_VARIANTS))
    if unknown:
        parser.error(f"unknown learners {unknown}; choose from {list(REFERENCE_VARIANTS)}")
    python = Path(args.venv) / "bin" / "python"
    if not python.exists():
        parser.error(f"{python} does not exist; build it with bench/jax_reference/build_venv.sh {args.venv}")
    if not (Path(args.reference_src) / "rlpd" / "agents" / "sac" / "sac_learner.py").exists():
        parser.error(f"{args.reference_src} is not a checkout of github.com/ikostrikov/rlpd (see README.md)")
    ns = argparse.Namespace(seconds=args.seconds, device="cpu", utd=20, compile=False)
    print(f"# travdata vs JAX reference {args.reference_src}; loadavg {agents.loadavg()}")
    for threads in (int(t) for t in args.threads.split(",")):
        gemm = agents.run_pinned(agents.worker_cmd(ns, names[0], threads, "gemm"), threads)
        print(f"## {threads} thread(s), cores {agents.cores_for(threads)}: GEMM {gemm['gflops']:.0f} GFLOP/s "
              f"({gemm['gflops_cpu']:.0f} per CPU-s)", flush=True)  # fmt: skip
        xla = {"XLA_FLAGS": ONE_THREAD_XLA} if threads == 1 else {}
        # compiled programs persist across the fresh worker processes (RLPD's UTD-20 program takes minutes)
        xla["JAX_COMPILATION_CACHE_DIR"] = str(Path(args.venv) / "compile-cache")
        for name in names:
            runs: dict[str, list[dict]] = {"travdata": [], "jax": []}
            for _ in range(args.rounds):
                runs["travdata"].append(agents.run_pinned(agents.worker_cmd(ns, name, threads), threads))
                cmd = [str(python), str(HERE / "reference_worker.py"), "--reference-src", args.reference_src,
                       "--config", name, "--seconds", str(args.seconds)]  # fmt: skip
                runs["jax"].append(agents.run_pinned(cmd, threads, xla))
            print(agents.report_line(name, runs, gemm, 20), flush=True)
    print(f"# loadavg at the end {agents.loadavg()}")


if __name__ == "__main__":
    main()
