"""The head camera: metric depth against a known box, pool pixels against grass, both backends."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from travdata.errors import ConfigError
from travdata.sim.camera import BACKENDS, CameraConfig, RGBDCamera
from travdata.sim.scene import Obstacle, Pool, SceneSpec
from travdata.sim.world import World

_BOX_XML = """<mujoco><visual><quality shadowsize="0"/></visual><worldbody>
<light pos="0 0 5" dir="0 0 -1" castshadow="false"/>
<geom name="ground" type="plane" size="10 10 .1" rgba=".26 .55 .2 1"/>
<body name="rig" pos="0 0 0.5"><camera name="head_camera" xyaxes="0 -1 0 0 0 1" fovy="58"/></body>
<geom name="box" type="box" size=".5 .5 .5" pos="{x} {y} .5" rgba="1 0 0 1"/>
</worldbody></mujoco>"""


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("face_m", "offset_m"), [(1.3, 0.0), (2.75, 0.2), (4.1, -0.3)])
def test_depth_equals_distance_to_box_face(backend: str, face_m: float, offset_m: float) -> None:
    model = mujoco.MjModel.from_xml_string(_BOX_XML.format(x=face_m + 0.5, y=offset_m))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = RGBDCamera(model, CameraConfig(backend=backend))
    frame = camera.render(data)
    camera.close()
    # The box face is a plane perpendicular to the optical axis: z-depth is the same in every pixel on it.
    red, green = frame.rgb[..., 0].astype(int), frame.rgb[..., 1].astype(int)
    face = (red > 120) & (red > 3 * green)  # strictly inside the red face (GL antialiases its edges)
    assert face.sum() > 50
    assert np.abs(frame.depth_m[face] - face_m).max() < 0.01
    assert frame.depth_mm()[24, 32] == pytest.approx(face_m * 1000, abs=10)


def _pool_scene() -> SceneSpec:
    # A pool covering the left part of the view from 0.5 m to 6 m ahead; grass elsewhere.
    return SceneSpec(
        name="pool-view",
        seed=0,
        goal_seed=0,
        arena_half_m=8.0,
        start=(0.0, 0.0, 0.0),
        goals=((5.0, -3.0),),
        pools=(Pool("rect", 3.25, 3.2, 0.0, (2.75, 3.0), 0.15),),
    )


def _ground_hits(world: World, width: int, height: int) -> np.ndarray:
    """Where each pixel's ray meets the ground plane z = 0, (H, W, 2); NaN where it points above the horizon."""
    cam = world.model.camera("head_camera").id
    f = (height / 2) / np.tan(np.deg2rad(world.model.cam_fovy[cam]) / 2)
    u = (np.arange(width) + 0.5 - width / 2) / f
    v = (np.arange(height) + 0.5 - height / 2) / f
    uu, vv = np.meshgrid(u, v)
    dirs = np.stack([uu, -vv, -np.ones_like(uu)], -1) @ world.data.cam_xmat[cam].reshape(3, 3).T
    pos = world.data.cam_xpos[cam]
    t = np.where(dirs[..., 2] < 0, -pos[2] / np.minimum(dirs[..., 2], -1e-9), np.nan)
    return pos[:2] + t[..., None] * dirs[..., :2]


@pytest.mark.parametrize("backend", BACKENDS)
def test_pool_pixels_differ_in_colour_from_grass(backend: str) -> None:
    spec = _pool_scene()
    world = World(spec, camera=CameraConfig(backend=backend))
    world.reset()
    frame = world.render()
    world.camera.close()
    hits = _ground_hits(world, 64, 48).reshape(-1, 2)
    near = np.isfinite(hits).all(1) & (np.linalg.norm(hits - world.base_xy(), axis=1) < 5.0)
    pool = spec.pools[0]
    deep_pool = near & ~_near_edge(pool, hits)
    deep_grass = near & ~pool.contains(np.nan_to_num(hits), margin_m=0.2)
    rgb = frame.rgb.reshape(-1, 3).astype(float)
    assert deep_pool.sum() > 100 and deep_grass.sum() > 100
    grass, pools = rgb[deep_grass], rgb[deep_pool]
    assert np.all(grass[:, 1] > grass[:, 0] + 20) and np.all(grass[:, 1] > grass[:, 2] + 20)  # green
    assert np.all(np.ptp(pools, axis=1) < 25)  # grey
    assert np.linalg.norm(pools.mean(0) - grass.mean(0)) > 60


def _near_edge(pool: Pool, xy: np.ndarray) -> np.ndarray:
    inner = Pool(pool.shape, pool.x, pool.y, pool.yaw, tuple(s - 0.2 for s in pool.size), pool.friction)
    return ~inner.contains(np.nan_to_num(xy))


def test_camera_sees_an_obstacle_at_its_distance_in_a_scene() -> None:
    spec = SceneSpec(
        name="box-ahead",
        seed=0,
        goal_seed=0,
        arena_half_m=8.0,
        start=(0.0, 0.0, 0.0),
        goals=((5.0, 3.0),),
        obstacles=(Obstacle("box", 2.5, 0.0, 0.0, (0.5, 1.0, 1.0)),),
    )
    world = World(spec)
    world.reset()
    frame = world.render()
    cam = world.model.camera("head_camera").id
    rot, pos = world.data.cam_xmat[cam].reshape(3, 3), world.data.cam_xpos[cam]
    f = 24 / np.tan(np.deg2rad(world.model.cam_fovy[cam]) / 2)
    uu, vv = np.meshgrid((np.arange(64) + 0.5 - 32) / f, (np.arange(48) + 0.5 - 24) / f)
    dirs = np.stack([uu, -vv, -np.ones_like(uu)], -1) @ rot.T
    t = (2.0 - pos[0]) / dirs[..., 0]  # the box's front face is the plane x = 2.0
    hit = pos + t[..., None] * dirs
    on_face = (hit[..., 2] > 0.05) & (hit[..., 2] < 0.95) & (np.abs(hit[..., 1]) < 0.9)
    expected = (hit - pos) @ -rot[:, 2]  # distance along the optical axis (camera looks along -z)
    assert on_face.sum() > 200
    assert np.abs(frame.depth_m[on_face] - expected[on_face]).max() < 0.01


def test_custom_resolution_and_bad_backend() -> None:
    world = World(_pool_scene(), camera=CameraConfig(width=32, height=24))
    world.reset()
    assert world.render().rgb.shape == (24, 32, 3)
    with pytest.raises(ConfigError, match="backend"):
        CameraConfig(backend="vulkan")


def test_depth_noise_grows_with_distance_and_dropout_blanks_pixels() -> None:
    model = mujoco.MjModel.from_xml_string(_BOX_XML.format(x=3.5, y=0.0))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    clean = RGBDCamera(model, CameraConfig()).render(data).depth_m
    noisy_cam = RGBDCamera(model, CameraConfig(depth_noise=0.01, depth_dropout=0.1, noise_seed=3))
    frames = np.stack([noisy_cam.render(data).depth_m for _ in range(20)])
    kept = frames > 0
    assert kept[:, clean > 0].mean() == pytest.approx(0.9, abs=0.03)
    assert not kept[:, clean == 0].any()  # sky stays invalid
    face = np.broadcast_to(np.abs(clean - 3.0) < 1e-3, frames.shape) & kept
    err = frames[face] - 3.0
    assert abs(err.mean()) < 0.01 and err.std() == pytest.approx(0.01 * 9.0, rel=0.15)
    again = RGBDCamera(model, CameraConfig(depth_noise=0.01, depth_dropout=0.1, noise_seed=3)).render(data)
    np.testing.assert_array_equal(again.depth_m, frames[0])
