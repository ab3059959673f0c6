"""How many of each scene's routes need a detour (the scene rule of travdata.sim.scene), and by how much.

Run: ``.venv/bin/python bench/scene_routes.py``. For the test scenes: the benchmark's first 20 test goals, each
measured from the start (as evaluation episodes run); for the training scene: every goal segment of every goal
sequence. Prints the share meeting the rule, the median metres of pool on the straight line and the median and
largest ratio of the pool-free path to the straight line. Nothing is asserted (tests/sim/test_scene_routes.py
does that).
"""

from __future__ import annotations

import time

import numpy as np


def main() -> None:
    """Print one line per scene."""
    from travdata.eval.benchmark.evaluation import test_goals
    from travdata.sim.scene import GOAL_SEEDS, check_route, generate_scene, route_needs_detour, scene_routes

    for name in ("sparse", "dense", "unseen", "train"):
        start = time.perf_counter()
        if name == "train":
            routes = [r for k in range(len(GOAL_SEEDS)) for r in scene_routes(generate_scene(name, None, k), False)]
        else:
            spec = generate_scene(name)
            routes = [check_route(spec, spec.start[:2], g) for g in test_goals(name, 20)]
        ratios = [r.detour_m / r.straight_m for r in routes if r.path]
        print(
            f"{name:7s} {sum(map(route_needs_detour, routes))}/{len(routes)} routes need a detour; pool on the line "
            f"median {np.median([r.pool_on_line_m for r in routes]):.1f} m, straight median "
            f"{np.median([r.straight_m for r in routes]):.1f} m, detour ratio median {np.median(ratios):.2f} "
            f"max {max(ratios):.2f} ({time.perf_counter() - start:.1f} s)"
        )


if __name__ == "__main__":
    main()
