"""MJCF fragments of a navigation scene: pools, obstacles and figures as geoms, for `travdata.sim.world` to splice.

Split from `travdata.sim.scene` (specs and their generator) so each module keeps one job; nothing here imports
MuJoCo either: the fragments are strings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from travdata.sim.scene_spec import (
    GRASS_RGBA,
    OBSTACLE_RGBA,
    POOL_PRIORITY,
    POOL_RGBA,
    POOL_TOP_M,
    SKIN_RGBA,
    Obstacle,
    SceneSpec,
)


@dataclass(frozen=True)
class SceneMjcf:
    """MJCF fragments of a scene: `asset` goes inside ``<asset>``, `worldbody` inside ``<worldbody>``."""

    asset: str
    worldbody: str


def _f(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _yaw_quat(yaw: float) -> str:
    return _f((math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)))


def _cone_mesh(n: int = 16) -> str:
    ring = [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n), 0.0) for k in range(n)]
    verts = [*ring, (0.0, 0.0, 1.0)]
    return _f([c for v in verts for c in v])


def scene_mjcf_parts(spec: SceneSpec) -> SceneMjcf:
    """MJCF for the ground (geom "ground"), pools ("pool_<i>") and obstacles ("obs_<i>_<part>").

    Pools are slabs with priority POOL_PRIORITY so their friction wins over the feet's; obstacles are static
    world geoms that collide with the robot (default contype/conaffinity 1).
    """
    ground_half = spec.arena_half_m + 3.0
    lines = [
        f'<geom name="ground" type="plane" size="{ground_half:.6g} {ground_half:.6g} 0.1" '
        f'rgba="{_f(GRASS_RGBA)}" '
        f'friction="{spec.grass_friction:.6g} 0.02 0.01" priority="1" condim="3"/>'
    ]
    slab = 0.02
    for i, pool in enumerate(spec.pools):
        common = (
            f'name="pool_{i}" rgba="{_f(POOL_RGBA)}" friction="{pool.friction:.6g} 0.005 0.0001" '
            f'priority="{POOL_PRIORITY}" condim="3"'
        )
        z = POOL_TOP_M - slab
        if pool.shape == "disk":
            lines.append(
                f'<geom {common} type="cylinder" size="{pool.size[0]:.6g} {slab}" pos="{pool.x:.6g} '
                f'{pool.y:.6g} {z:.6g}"/>'
            )
        else:
            lines.append(
                f'<geom {common} type="box" size="{pool.size[0]:.6g} {pool.size[1]:.6g} {slab}" '
                f'pos="{pool.x:.6g} {pool.y:.6g} {z:.6g}" quat="{_yaw_quat(pool.yaw)}"/>'
            )
    for i, obs in enumerate(spec.obstacles):
        lines.append(_obstacle_xml(i, obs))
    verts = _cone_mesh()
    asset = "".join(
        f'<mesh name="scene_cone_{i}" scale="{o.size[0]:.6g} {o.size[0]:.6g} {o.size[1]:.6g}" vertex="{verts}"/>'
        for i, o in enumerate(spec.obstacles)
        if o.kind == "cone"
    )
    return SceneMjcf(asset=asset, worldbody="\n    ".join(lines))


def _obstacle_xml(i: int, o: Obstacle) -> str:
    rgba = _f(OBSTACLE_RGBA[o.kind])
    name = f"obs_{i}"
    if o.kind == "cone":
        r, h = o.size
        return f'<geom name="{name}_cone" type="mesh" mesh="scene_cone_{i}" pos="{o.x:.6g} {o.y:.6g} 0" rgba="{rgba}"/>'
    if o.kind == "tree":
        r, h = o.size
        return (
            f'<geom name="{name}_trunk" type="cylinder" size="{r:.6g} {h / 2:.6g}" '
            f'pos="{o.x:.6g} {o.y:.6g} {h / 2:.6g}" rgba="{rgba}"/>'
        )
    if o.kind in ("box", "wall"):
        hx, hy, h = o.size
        return (
            f'<geom name="{name}_{o.kind}" type="box" size="{hx:.6g} {hy:.6g} {h / 2:.6g}" '
            f'pos="{o.x:.6g} {o.y:.6g} {h / 2:.6g}" quat="{_yaw_quat(o.yaw)}" rgba="{rgba}"/>'
        )
    return _human_xml(name, o)


def _human_xml(name: str, o: Obstacle) -> str:
    s = o.size[0] / 1.75
    q = _yaw_quat(o.yaw)
    body = _f(OBSTACLE_RGBA["human"])
    skin = _f(SKIN_RGBA)
    legs = 0.85 * s
    parts = [
        f'<geom name="{name}_legl" type="capsule" size="{0.07 * s:.4g}" fromto="0 0.1 {0.07 * s:.4g} 0 0.1 '
        f'{legs:.4g}" rgba="{body}"/>',
        f'<geom name="{name}_legr" type="capsule" size="{0.07 * s:.4g}" fromto="0 -0.1 {0.07 * s:.4g} 0 -0.1 '
        f'{legs:.4g}" rgba="{body}"/>',
        f'<geom name="{name}_torso" type="box" size="{0.12 * s:.4g} {0.2 * s:.4g} {0.28 * s:.4g}" '
        f'pos="0 0 {legs + 0.26 * s:.4g}" rgba="{body}"/>',
        f'<geom name="{name}_arml" type="capsule" size="{0.05 * s:.4g}" '
        f'fromto="0 {0.26 * s:.4g} {legs + 0.5 * s:.4g} '
        f'0 {0.27 * s:.4g} {legs:.4g}" rgba="{skin}"/>',
        f'<geom name="{name}_armr" type="capsule" size="{0.05 * s:.4g}" fromto="0 {-0.26 * s:.4g} '
        f'{legs + 0.5 * s:.4g} 0 {-0.27 * s:.4g} {legs:.4g}" rgba="{skin}"/>',
        f'<geom name="{name}_head" type="sphere" size="{0.11 * s:.4g}" pos="0 0 {1.75 * s - 0.11 * s:.4g}" '
        f'rgba="{skin}"/>',
    ]
    return f'<body name="{name}" pos="{o.x:.6g} {o.y:.6g} 0" quat="{q}">' + "".join(parts) + "</body>"


__all__ = ["SceneMjcf", "scene_mjcf_parts"]
