"""Registers the planner environment with Gymnasium: ``gymnasium.make("travdata/Planner-v0", scene=...)``.

Only the id and an entry-point string are registered, so importing `travdata.sim` loads Gymnasium but not
MuJoCo; the environment module is imported on the first ``gymnasium.make``. Without importing travdata
first, ``gymnasium.make("travdata.sim:travdata/Planner-v0")`` imports it on the way.
"""

from __future__ import annotations

import gymnasium as gym

PLANNER_ENV_ID = "travdata/Planner-v0"
"""The planner environment: `travdata.sim.planner_env.make_planner_env` (actions normalised to [-1, 1])."""
PLANNER_ENTRY_POINT = "travdata.sim.planner_env:make_planner_env"


def register_envs() -> None:
    """Register travdata's environments with Gymnasium (once; a second call changes nothing)."""
    if PLANNER_ENV_ID not in gym.registry:
        gym.register(id=PLANNER_ENV_ID, entry_point=PLANNER_ENTRY_POINT)


__all__ = ["PLANNER_ENTRY_POINT", "PLANNER_ENV_ID", "register_envs"]
