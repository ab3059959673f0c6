"""MuJoCo simulation: quadruped, locomotion controller and critic, scenes, RGB-D camera, demonstrators.

Importing the package registers the planner environment with Gymnasium as ``travdata/Planner-v0``
(`travdata.sim.registration`; MuJoCo itself loads only when an environment is made).
"""

from travdata.sim.registration import PLANNER_ENV_ID, register_envs

register_envs()

__all__ = ["PLANNER_ENV_ID", "register_envs"]
