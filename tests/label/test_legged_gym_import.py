"""A legged_gym Go1 critic (rsl_rl checkpoint, 48 inputs) imported with the legged_gym-go1 preset relabels a log.

The log is travdata's sample log (joints named in the Unitree SDK order FR, FL, RR, RL), converted with the go1
mapping; a `locomotion.last_action` column is added to the dataset here, named as the converter's last_action
role names a Float32MultiArray's components (action_0, action_1, ...: no joint names). The critic inputs are
checked against a 48-vector built by hand from legged_gym's formulas, through the values relabelling writes:
with closed-form inference traversability.value = V_flat(g) - V^c(o), so a wrong, missing or misordered input
changes it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from label_builders import FPS  # noqa: F401  (sets torch to one thread for the shared test machine)
from torch import nn

from travdata.io import features as F
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log
from travdata.io.dataset import LocalDataset
from travdata.io.dataset.edit import copy_with_features
from travdata.io.logs.open_log import group_logs
from travdata.label.critic_import import import_critic
from travdata.label.critic_spec import load_critic_spec
from travdata.label.estimator_file import load_estimator
from travdata.label.mc_dropout import plain_forward
from travdata.label.relabel import RelabelSettings, relabel_dataset

LEGGED_GYM_ORDER = [f"{leg}_{part}_joint" for leg in ("FL", "FR", "RL", "RR") for part in ("hip", "thigh", "calf")]
DEFAULTS = {"hip": {"FL": 0.1, "FR": -0.1, "RL": 0.1, "RR": -0.1}, "thigh": {"F": 0.8, "R": 1.0}, "calf": -1.5}


def legged_gym_default(name: str) -> float:
    """legged_gym's A1/Go1 default joint angle of `name` (rad)."""
    leg, part, _ = name.split("_")
    if part == "hip":
        return DEFAULTS["hip"][leg]
    return DEFAULTS["thigh"][leg[0]] if part == "thigh" else DEFAULTS["calf"]


class RslRlActorCritic(nn.Module):
    """Shaped like rsl_rl's ActorCritic: actor and critic Sequentials of Linear + ELU, an action std."""

    def __init__(self, obs: int = 48, hidden=(32, 16), actions: int = 12) -> None:
        super().__init__()

        def mlp(out: int) -> nn.Sequential:
            layers, n_in = [], obs
            for h in hidden:
                layers += [nn.Linear(n_in, h), nn.ELU()]
                n_in = h
            return nn.Sequential(*layers, nn.Linear(n_in, out))

        torch.manual_seed(7)
        self.actor, self.critic = mlp(actions), mlp(1)
        self.std = nn.Parameter(torch.ones(actions))


def save_rsl_rl_checkpoint(path: Path) -> RslRlActorCritic:
    """A `model_1500.pt` as rsl_rl's OnPolicyRunner.save writes it."""
    model = RslRlActorCritic()
    torch.save({"model_state_dict": model.state_dict(), "optimizer_state_dict": {}, "iter": 1500, "infos": None}, path)
    return model


def gravity_in_body(quat_xyzw: np.ndarray) -> np.ndarray:
    """(0, 0, -1) in the body frame: R(q)^T g, with R built from the unit quaternion (N, 4) -> (N, 3)."""
    out = []
    for x, y, z, w in quat_xyzw / np.linalg.norm(quat_xyzw, axis=1, keepdims=True):
        rot = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        out.append(rot.T @ np.array([0.0, 0.0, -1.0]))
    return np.array(out)


def hand_built_obs(cols: dict[str, np.ndarray], joint_names: list[str]) -> np.ndarray:
    """legged_gym's compute_observations, written out for dataset columns (N, 48)."""
    perm = [joint_names.index(n) for n in LEGGED_GYM_ORDER]
    default = np.array([legged_gym_default(n) for n in LEGGED_GYM_ORDER])
    n = len(cols[F.ACTION])
    lin_vel = np.column_stack([cols[F.VELOCITY][:, :2], np.zeros(n)]) * 2.0
    return np.hstack([
        lin_vel,
        cols[F.IMU_ANGULAR_VELOCITY] * 0.25,
        gravity_in_body(cols[F.IMU_ORIENTATION]),
        cols[F.ACTION] * np.array([2.0, 2.0, 0.25]),
        cols[F.JOINT_POSITION][:, perm] - default,
        cols[F.JOINT_VELOCITY][:, perm] * 0.05,
        cols[F.LOCO_LAST_ACTION],
    ])


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> Path:
    """A converted 2 s sample log with a `locomotion.last_action` column (placeholder names) added."""
    tmp = tmp_path_factory.mktemp("lg")
    log = write_sample_log(tmp / "go1.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    convert_logs(group_logs([log]), tmp / "plain", load_mapping("go1"), ConvertOptions(fps=5.0), executor="inline")
    dataset = LocalDataset(tmp / "plain")
    n = len(dataset)
    last_action = (0.05 * np.arange(n)[:, None] - 0.02 * np.arange(12)[None, :]).astype(np.float32)
    feature = {"dtype": "float32", "shape": [12], "names": [f"action_{i}" for i in range(12)]}
    copy_with_features(dataset, tmp / "ds", {F.LOCO_LAST_ACTION: (last_action, feature)})
    return tmp / "ds"


@pytest.fixture(scope="module")
def relabelled(converted, tmp_path_factory) -> dict:
    """The critic imported with the preset (V_flat from the critic, `--flat-from nominal`) and a relabel."""
    tmp = tmp_path_factory.mktemp("lg_relabel")
    model = save_rsl_rl_checkpoint(tmp / "model_1500.pt")
    made = import_critic(tmp / "model_1500.pt", "nominal", input_spec=load_critic_spec("legged_gym-go1"))
    made.estimator.save(tmp / "go1.safetensors")
    loaded = load_estimator(tmp / "go1.safetensors")
    info = json.loads((converted / "meta" / "info.json").read_text())
    relabel_dataset(converted, tmp / "out", loaded, RelabelSettings(inference="closed_form"))
    return {"model": model, "estimator": loaded.estimator, "out": tmp / "out", "info": info}


def _columns(root: Path, names: list[str]) -> dict[str, np.ndarray]:
    import pandas as pd

    frame = pd.concat([pd.read_parquet(p) for p in sorted((root / "data").glob("*/*.parquet"))])
    frame = frame.sort_values("index")
    return {n: np.stack(frame[n].to_numpy()).astype(np.float64) for n in names}


def test_the_converted_log_lists_joints_in_another_order_than_legged_gym(relabelled):
    names = relabelled["info"]["features"][F.JOINT_POSITION]["names"]
    assert sorted(names) == sorted(LEGGED_GYM_ORDER) and names != LEGGED_GYM_ORDER


def test_relabelled_value_is_v_flat_minus_the_critic_of_the_hand_built_48_vector(relabelled):
    wanted = [F.VELOCITY, F.IMU_ANGULAR_VELOCITY, F.IMU_ORIENTATION, F.ACTION, F.JOINT_POSITION, F.JOINT_VELOCITY,
              F.LOCO_LAST_ACTION, "traversability.value"]
    cols = _columns(relabelled["out"], wanted)
    obs = hand_built_obs(cols, relabelled["info"]["features"][F.JOINT_POSITION]["names"])
    assert obs.shape[1] == 48
    with torch.no_grad():
        critic = relabelled["model"].critic(torch.as_tensor(obs, dtype=torch.float32)).squeeze(-1).double().numpy()
    v_flat = plain_forward(relabelled["estimator"].v_flat, cols[F.ACTION].astype(np.float32))
    frames = [0, 3, len(obs) // 2, len(obs) - 1]
    np.testing.assert_allclose(cols["traversability.value"][frames], (v_flat - critic)[frames], atol=2e-5)


def test_spec_built_inputs_equal_the_hand_built_vector(relabelled, converted):
    est = relabelled["estimator"]
    cols = _columns(converted, [*est.critic_input.features, "episode_index"])
    names = {k: v.get("names") for k, v in relabelled["info"]["features"].items()}
    built = est.critic_input.build(cols, cols["episode_index"], names)
    hand = hand_built_obs(cols, names[F.JOINT_POSITION])
    np.testing.assert_allclose(built[[0, 1, 5]], hand[[0, 1, 5]], atol=1e-5)


def test_imported_v_flat_is_the_critic_at_the_nominal_flat_ground_observation(relabelled):
    g = np.array([[0.5, -0.2, 0.3], [0.0, 0.0, 0.0]])
    nominal = np.hstack([
        np.column_stack([g[:, :2] * 2.0, np.zeros(2)]),  # base velocity as commanded
        np.column_stack([np.zeros((2, 2)), g[:, 2] * 0.25]),  # yaw rate as commanded
        np.tile([0.0, 0.0, -1.0], (2, 1)),  # upright
        g * np.array([2.0, 2.0, 0.25]),
        np.zeros((2, 36)),  # default pose, joints still, last actions zero
    ])
    with torch.no_grad():
        expected = relabelled["model"].critic(torch.as_tensor(nominal, dtype=torch.float32)).squeeze(-1).numpy()
    got = plain_forward(relabelled["estimator"].v_flat, g.astype(np.float32))
    np.testing.assert_allclose(got, expected, atol=1e-5)


def test_estimator_file_records_the_preset_and_the_gains_rule(relabelled):
    est = relabelled["estimator"]
    assert est.critic_input.size == 48 and est.v_terrain.input_size == 48
    assert est.provenance["input_spec"]["source"] == "preset:legged_gym-go1"
    builtin = load_estimator("builtin").estimator
    ratio = est.provenance["gains_rule"]["value_scale_ratio"]
    assert est.gains.a == builtin.gains.a
    assert est.gains.b == pytest.approx(builtin.gains.b / ratio)
