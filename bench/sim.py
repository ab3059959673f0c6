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

import mujoco
import numpy as np

from travdata.sim.camera import CameraConfig, RGBDCamera
from travdata.sim.planner_env import PlannerEnv, PlannerEnvConfig
from travdata.sim.scene import generate_scene
from travdata.sim.world import World


def _rate(fn: object, seconds: float) -> float:
    """Calls per second of `fn` over about `seconds` of wall time (after one warm-up call)."""
    fn()  # type: ignore[operator]
    n, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        fn()  # type: ignore[operator]
        n += 1
    return n / elapsed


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

    physics = _rate(lambda: mujoco.mj_step(model, data), args.seconds)
    print(f"physics steps/s        {physics:10.0f}")
    world.reset()
    control = _rate(lambda: world.step((0.5, 0.0, 0.2)), args.seconds)
    print(f"control steps/s        {control:10.0f}   (50 Hz controller + 10 physics ticks + ground truth)")

    world.reset()
    for backend in ("ray", "gl"):
        cam = RGBDCamera(model, CameraConfig(width=args.width, height=args.height, backend=backend), "trunk")
        fps = _rate(lambda cam=cam: cam.render(data), args.seconds)
        cam.close()
        print(f"camera RGB-D frames/s  {fps:10.0f}   ({backend}, {args.width}x{args.height})")

    env = PlannerEnv(PlannerEnvConfig(scene=args.scene, camera=CameraConfig(width=args.width, height=args.height)))
    env.reset(seed=0)
    rng = np.random.default_rng(0)

    def planner_step() -> None:
        _obs, _r, terminated, truncated, _info = env.step(rng.uniform(-0.1, 0.2, size=3))
        if terminated or truncated:
            env.reset()

    print(f"planner steps/s        {_rate(planner_step, args.seconds):10.1f}   (5 Hz env: 10 control steps + camera)")


if __name__ == "__main__":
    main()
