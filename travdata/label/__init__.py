"""Traversability estimation from the locomotion critic, and relabelling datasets with rewards.

Public API (imported lazily, so `import travdata.label` does not pull in torch):

* estimator files: `EstimatorFile`, `load_estimator`, `BUILTIN` (travdata.label.estimator_file)
* networks and critic import: `ValueNet`, `load_critic` (network, critic_import)
* inference: `mc_dropout`, `plain_forward`, `INFERENCE_MODES` (mc_dropout)
* composition: `compose`, `Gains`, `TrackSpec`, `Traversability` (compose)
* estimators: `make_estimator`, `check_features` (estimators); SysID: `fit_sysid`, `SysIdModel` (sysid)
* fitting from arrays: `fit_v_flat`, `fine_tune_v_terrain`, `discounted_returns`, `TrainConfig` (fit)
* relabel and pictures: `relabel_dataset`, `RelabelSettings`, `RewardWeights`, `plot_relabelled`
"""

from __future__ import annotations

import importlib

_WHERE = {
    "BUILTIN": "estimator_file",
    "EstimatorFile": "estimator_file",
    "INFERENCE_MODES": "estimator_file",
    "LoadedEstimator": "estimator_file",
    "load_estimator": "estimator_file",
    "ValueNet": "network",
    "load_critic": "critic_import",
    "mc_dropout": "mc_dropout",
    "plain_forward": "mc_dropout",
    "Gains": "compose",
    "TrackSpec": "compose",
    "Traversability": "compose",
    "compose": "compose",
    "check_features": "estimators",
    "make_estimator": "estimators",
    "SysIdModel": "sysid",
    "fit_sysid": "sysid",
    "TrainConfig": "fit",
    "discounted_returns": "fit",
    "fine_tune_v_terrain": "fit",
    "fit_v_flat": "fit",
    "RelabelSettings": "relabel",
    "relabel_dataset": "relabel",
    "RewardWeights": "rewards",
    "planner_rewards": "rewards",
    "plot_relabelled": "plot",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"travdata.label.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'travdata.label' has no attribute {name!r}")


__all__ = sorted(_WHERE)
