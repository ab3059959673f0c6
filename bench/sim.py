"""Time the simulator on one core: physics steps/s, RGB-D camera frames/s (both backends), planner steps/s.

Run: ``OMP_NUM_THREADS=1 .venv/bin/python bench/sim.py [--scene dense] [--width 64 --height 48]``.
Targets from issue 3: >= 200 RGB-D frames/s at 64x48, >= 100 planner steps/s including physics, control
and camera. Numbers depend on how busy the machine is; run it alone.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("LP_NUM_THREADS", "1")  # Mesa's llvmpipe would otherwise render on every core

import mujoco
import numpy as np

from travdata.sim.camera import CameraConfig, RGBDCamera
from travdata.sim.planner_env import PlannerEnv, PlannerEnvConfig
from travdata.sim.scene import generate_scene
from travdata.sim.world import World


def _rate(fn: object, seconds: float) -> tuple[float, float]:
    """Calls per wall-clock second and per CPU second of `fn` over about `seconds` (after a warm-up call).

    On a shared machine the CPU-time rate is the better single-core figure: it does not count the time
    the process waited for a core.
    """
    fn()  # type: ignore[operator]
    n, start, cpu = 0, time.perf_counter(), time.process_time()
    while (elapsed := time.perf_counter() - start) < seconds:
        fn()  # type: ignore[operator]
        n += 1
    return n / elapsed, n / max(time.process_time() - cpu, 1e-9)


def _show(label: str, rates: tuple[float, float], note: str = "") -> None:
    print(f"{label:24s}{rates[0]:10.1f} /s wall {rates[1]:10.1f} /s cpu   {note}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="dense")
    parser.add_argument("--width", type=int, default=64)
    parser.add_argument("--height", type=int, default=48)
    parser.add_argument("--seconds", type=float, default=3.0, help="wall time per measurement")
    args = parser.parse_args()

    scene = generate_scene(args.scene)
    world = World(scene, camera=None)
    world.reset()
    model, data = world.model, world.data
    print(f"scene {args.scene}: {model.ngeom} geoms, timestep {model.opt.timestep * 1e3:g} ms")

    _show("physics steps", _rate(lambda: mujoco.mj_step(model, data), args.seconds))
    world.reset()
    _show("control steps", _rate(lambda: world.step((0.5, 0.0, 0.2)), args.seconds), "(controller + 10 ticks + truth)")

    world.reset()
    for backend in ("ray", "gl"):
        cam = RGBDCamera(model, CameraConfig(width=args.width, height=args.height, backend=backend), "trunk")
        fps = _rate(lambda cam=cam: cam.render(data), args.seconds)
        cam.close()
        _show(f"camera RGB-D frames {backend}", fps, f"({args.width}x{args.height})")

    env = PlannerEnv(PlannerEnvConfig(scene=args.scene, camera=CameraConfig(width=args.width, height=args.height)))
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def planner_step() -> None:
        _obs, _r, terminated, truncated, _info = env.step(rng.uniform(-0.1, 0.2, size=3))
        if terminated or truncated:
            env.reset()

    _show("planner steps", _rate(planner_step, args.seconds), "(5 Hz env: 10 control steps + camera)")


if __name__ == "__main__":
    main()
