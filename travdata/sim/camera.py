"""The robot's egocentric RGB-D camera, rendered headless on a CPU (ray casting or OpenGL), and a chase view.

Two backends give the same kind of frame (RGB uint8 and z-depth in metres, 0 where nothing is within range):

- ``ray`` casts one ray per pixel with ``mj_multiRay`` and colours each hit by its geom's colour with simple
  diffuse shading. No GL context is needed, it is deterministic, and at 64x48 it renders several hundred
  frames per second on one core.
- ``gl`` uses ``mujoco.Renderer`` (EGL or OSMesa; set ``MUJOCO_GL`` before MuJoCo is first imported,
  this module defaults it to ``osmesa``). The model needs ``shadowsize="0"`` and an offscreen buffer at
  least as large as the image (`travdata.sim.world` sets both).

Depth is the distance along the optical axis (as a RealSense reports it), not along the ray.

`ChaseCamera` casts the same kind of rays from a viewpoint behind and above the robot: the third-person view
of `PlannerEnv`'s ``rgb_array_chase`` render mode, GL-free.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError

os.environ.setdefault("MUJOCO_GL", "osmesa")  # before MuJoCo's first import, which picks its GL backend

import mujoco
from mujoco.rendering.classic import gl_context

BACKENDS = ("ray", "gl")

SKY_RGB = (0.62, 0.78, 0.95)
"""Colour of pixels whose ray hits nothing (ray backend)."""
_LIGHT_DIR = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])


def _ensure_headless_gl() -> None:
    """Switch MuJoCo to an offscreen GL context when it picked GLFW but there is no display.

    MuJoCo chooses its GL backend when first imported; if that happened before MUJOCO_GL was set (any
    module importing mujoco first), it chose GLFW, which cannot open a window on a headless machine. Then
    use the backend MUJOCO_GL names (egl or osmesa, default osmesa) for the Renderers created from here on.
    """
    current = getattr(gl_context, "GLContext", None)
    if os.environ.get("DISPLAY") or (current is not None and "glfw" not in current.__module__):
        return
    choice = os.environ.get("MUJOCO_GL", "osmesa").lower()
    name = "egl" if choice == "egl" else "osmesa"
    try:
        module = importlib.import_module(f"mujoco.{name}")
    except ImportError as exc:
        raise ConfigError(
            f"camera backend 'gl' needs an offscreen OpenGL ({name}); install libosmesa6 (Debian) or EGL drivers, "
            "or use the GL-free backend 'ray'"
        ) from exc
    gl_context.GLContext = module.GLContext


@dataclass(frozen=True)
class CameraConfig:
    """Image size, range and backend of the head camera."""

    width: int = 64
    height: int = 48
    max_depth_m: float = 10.0
    """Hits farther than this read as 0 (invalid), as on a real depth sensor."""
    backend: str = "ray"
    """``ray`` (GL-free, fast) or ``gl`` (mujoco.Renderer)."""
    camera: str = "head_camera"
    """Name of the MJCF camera to render from (its fovy sets the field of view)."""
    depth_noise: float = 0.0
    """Stereo-like depth noise: Gaussian with std ``depth_noise * z**2`` metres (0.005 is RealSense-like)."""
    depth_dropout: float = 0.0
    """Fraction of valid depth pixels randomly set invalid (0) per frame."""
    noise_seed: int = 0
    """Seeds the depth noise and dropout, so noisy runs repeat."""

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ConfigError(f"camera backend {self.backend!r} unknown; choose one of {BACKENDS}")
        if self.width < 1 or self.height < 1:
            raise ConfigError(f"camera size {self.width}x{self.height} must be positive")
        if self.max_depth_m <= 0:
            raise ConfigError(f"camera max_depth_m {self.max_depth_m} must be positive")
        if self.depth_noise < 0 or not 0 <= self.depth_dropout < 1:
            raise ConfigError(
                f"camera depth_noise {self.depth_noise} must be >= 0 and depth_dropout {self.depth_dropout} in [0, 1)"
            )


DEFAULT_CAMERA = CameraConfig()
"""64x48, ray backend, 10 m range, the robot's head camera."""


@dataclass(frozen=True)
class RGBDFrame:
    """One camera frame: `rgb` uint8 (H, W, 3) and `depth_m` float32 (H, W), 0 where invalid."""

    rgb: np.ndarray
    depth_m: np.ndarray

    def depth_mm(self) -> np.ndarray:
        """Depth as uint16 millimetres (the 16UC1 encoding of ROS depth images), 0 where invalid."""
        return np.clip(np.rint(self.depth_m * 1000.0), 0, 65535).astype(np.uint16)


class _RayGrid:
    """One ray per pixel of a pinhole camera, cast with ``mj_multiRay``; the GL-free renderer of both views.

    Directions follow MuJoCo's camera frame (looking along -z, x right, y up); `cast` turns them by the
    camera's world rotation `mat` (columns: the camera's x, y, z axes) and shades each hit by its geom's
    colour and the angle to a fixed light.
    """

    def __init__(self, model: object, width: int, height: int, fovy_rad: float) -> None:
        self.model = model
        self.width, self.height = width, height
        f = (height / 2.0) / np.tan(fovy_rad / 2.0)
        u = (np.arange(width) + 0.5 - width / 2.0) / f
        v = (np.arange(height) + 0.5 - height / 2.0) / f
        uu, vv = np.meshgrid(u, v)
        dirs = np.stack([uu, -vv, -np.ones_like(uu)], axis=-1).reshape(-1, 3)
        norm = np.linalg.norm(dirs, axis=1, keepdims=True)
        self._dirs_cam = dirs / norm
        self._cos = (1.0 / norm[:, 0]).astype(np.float64)
        n = width * height
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n, dtype=np.float64)
        self._normal = np.zeros(n * 3, dtype=np.float64)
        self._geom_rgb = self._geom_colours(model)

    @staticmethod
    def _geom_colours(model: object) -> np.ndarray:
        rgb = np.asarray(model.geom_rgba)[:, :3].astype(np.float64).copy()
        matid = np.asarray(model.geom_matid)
        has_mat = matid >= 0
        rgb[has_mat] = np.asarray(model.mat_rgba)[matid[has_mat], :3]
        return np.vstack([rgb, SKY_RGB])  # last row: no hit

    def cast(self, data: object, pos: np.ndarray, mat: np.ndarray, exclude_body: int, max_depth_m: float) -> RGBDFrame:
        """The view from `pos` (3,) with rotation `mat` (3, 3); z-depth 0 beyond `max_depth_m` or with no hit."""
        vec = np.ascontiguousarray(self._dirs_cam @ mat.T).reshape(-1)
        mujoco.mj_multiRay(
            self.model,
            data,
            pos,
            vec,
            None,
            True,
            exclude_body,
            self._geomid,
            self._dist,
            self._normal,
            len(self._geomid),
            max_depth_m / float(self._cos.min()),
        )
        hit = self._geomid >= 0
        depth = np.where(hit, self._dist * self._cos, 0.0)
        depth[depth > max_depth_m] = 0.0
        normals = self._normal.reshape(-1, 3)
        shade = np.where(hit, 0.55 + 0.45 * np.clip(normals @ _LIGHT_DIR, 0.0, 1.0), 1.0)
        colour = self._geom_rgb[np.where(hit, self._geomid, -1)] * shade[:, None]
        rgb = np.clip(colour * 255.0 + 0.5, 0, 255).astype(np.uint8).reshape(self.height, self.width, 3)
        return RGBDFrame(rgb=rgb, depth_m=depth.astype(np.float32).reshape(self.height, self.width))


class RGBDCamera:
    """Renders `RGBDFrame`s from a named camera of a MuJoCo model.

    `exclude_body` names a body whose geoms the rays ignore (the body carrying the camera), ray backend only.
    Call `render(data)` after the physics has stepped (camera poses come from ``data.cam_xpos``/``cam_xmat``).
    """

    def __init__(self, model: object, config: CameraConfig = DEFAULT_CAMERA, exclude_body: str | None = None):
        self.model = model
        self.config = config
        self._cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, config.camera)
        if self._cam < 0:
            raise ConfigError(f"model has no camera named {config.camera!r}; add one or set CameraConfig.camera")
        self._exclude = -1
        if exclude_body is not None:
            self._exclude = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, exclude_body)
        fovy = np.deg2rad(float(model.cam_fovy[self._cam]))
        self._rays = _RayGrid(model, config.width, config.height, fovy)
        self._rng = np.random.default_rng(config.noise_seed)
        self._renderer = None
        if config.backend == "gl":
            _ensure_headless_gl()
            glob = model.vis.global_
            w, h = config.width, config.height
            glob.offwidth, glob.offheight = max(glob.offwidth, w), max(glob.offheight, h)  # room for the image
            self._renderer = mujoco.Renderer(model, h, w)

    def reseed(self, seed: int) -> None:
        """Restart the depth noise and dropout from `seed` (combined with the config's noise_seed): the planner
        env calls it from `reset(seed=...)`, so a seeded episode sees the same noisy frames every time."""
        self._rng = np.random.default_rng([self.config.noise_seed, seed])

    def render(self, data: object) -> RGBDFrame:
        """The current view as an RGBDFrame (with the configured depth noise and dropout, if any)."""
        frame = self._render_gl(data) if self._renderer is not None else self._render_ray(data)
        cfg = self.config
        if cfg.depth_noise == 0 and cfg.depth_dropout == 0:
            return frame
        depth = frame.depth_m
        valid = depth > 0
        noisy = depth + (cfg.depth_noise * depth * depth * self._rng.standard_normal(depth.shape)).astype(np.float32)
        noisy = np.clip(noisy, 1e-3, cfg.max_depth_m)
        drop = self._rng.random(depth.shape) < cfg.depth_dropout
        return RGBDFrame(rgb=frame.rgb, depth_m=np.where(valid & ~drop, noisy, 0.0).astype(np.float32))

    def _render_ray(self, data: object) -> RGBDFrame:
        pos = np.asarray(data.cam_xpos[self._cam], dtype=np.float64)
        mat = np.asarray(data.cam_xmat[self._cam], dtype=np.float64).reshape(3, 3)
        return self._rays.cast(data, pos, mat, self._exclude, self.config.max_depth_m)

    def _render_gl(self, data: object) -> RGBDFrame:
        r = self._renderer
        assert r is not None
        r.disable_depth_rendering()
        r.update_scene(data, camera=self._cam)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(data, camera=self._cam)
        depth = r.render().astype(np.float32)
        depth[(depth > self.config.max_depth_m) | ~np.isfinite(depth)] = 0.0
        return RGBDFrame(rgb=rgb, depth_m=depth)

    def close(self) -> None:
        """Free the GL context (gl backend); the ray backend holds nothing."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


@dataclass(frozen=True)
class ChaseViewConfig:
    """A third-person view that follows the robot from behind and above, looking at its base."""

    width: int = 160
    height: int = 120
    fovy_deg: float = 60.0
    behind_m: float = 2.5
    """Horizontal distance behind the base, along its heading."""
    above_m: float = 1.6
    """Height of the viewpoint above the ground."""
    max_range_m: float = 30.0
    """Rays that hit nothing within this range show the sky."""

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise ConfigError(f"chase view size {self.width}x{self.height} must be positive")
        if not 0 < self.fovy_deg < 180 or self.behind_m <= 0 or self.max_range_m <= 0:
            raise ConfigError(
                f"chase view needs 0 < fovy_deg < 180, behind_m > 0 and max_range_m > 0, got {self.fovy_deg}, "
                f"{self.behind_m}, {self.max_range_m}"
            )


class ChaseCamera:
    """Renders the `ChaseViewConfig` view GL-free (one ray per pixel, as the ray backend of `RGBDCamera`).

    The robot's own geoms are drawn (nothing is excluded); the viewpoint keeps level with the ground and turns
    with the base's yaw, so the robot stays in the centre of the image.
    """

    def __init__(self, model: object, config: ChaseViewConfig = ChaseViewConfig()) -> None:
        self.config = config
        self._rays = _RayGrid(model, config.width, config.height, np.deg2rad(config.fovy_deg))

    def pose(self, base_xyz: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Viewpoint (3,) and rotation (3, 3) (columns: the camera's x, y, z axes; it looks along -z)."""
        cfg = self.config
        heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        pos = np.asarray(base_xyz, dtype=np.float64) - cfg.behind_m * heading
        pos[2] = cfg.above_m
        forward = np.asarray(base_xyz, dtype=np.float64) - pos
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        return pos, np.column_stack([right, up, -forward])

    def render(self, data: object, base_xyz: np.ndarray, yaw: float) -> np.ndarray:
        """The view of the robot whose base is at `base_xyz` (m) heading `yaw` (rad): uint8 (H, W, 3)."""
        pos, mat = self.pose(base_xyz, yaw)
        return self._rays.cast(data, pos, mat, -1, self.config.max_range_m).rgb


__all__ = [
    "BACKENDS",
    "DEFAULT_CAMERA",
    "SKY_RGB",
    "CameraConfig",
    "ChaseCamera",
    "ChaseViewConfig",
    "RGBDCamera",
    "RGBDFrame",
]
