"""phyplan_envs: the five PhyPlan physical-reasoning tasks as MuJoCo Gymnasium environments.

``import phyplan_envs`` registers ``phyplan/<Task>-v<version>`` for every registered task
(:mod:`phyplan_envs.tasks`: ours, Launch, Slide, Bounce and Bridge (``-v0``) and Ricochet (``-v1``),
and those of other installed packages), as ``ENV_ID_OF`` lists them;
``gymnasium.make("phyplan/Launch-v0")`` then builds one.
"""
from __future__ import annotations

import warnings

import gymnasium as gym

from phyplan_envs._version import __version__

with warnings.catch_warnings():
    # dm_control (imported for MJCF) probes GLFW at import and, with no display and no MUJOCO_GL,
    # warns that X11 is missing. Nothing renders through dm_control; our renderer picks its own
    # backend when the first frame is drawn (phyplan_envs.rendering).
    warnings.filterwarnings("ignore", message=".*DISPLAY environment variable is missing")
    from phyplan_envs.catalog import TOOL_CATALOG, ToolKind, tool_variant
    from phyplan_envs.description import TaskDescription, reward
    from phyplan_envs.env import PhyPlanEnv
    from phyplan_envs.realism import SETTINGS, RealismConfig
    from phyplan_envs.registration import make_task
    from phyplan_envs.tasks import BROKEN_TASKS, HELD_OUT_TASKS, OPEN_TASKS, TASKS, get_task

#: The tasks agents run on by default ("all tasks"): every registered one but the held-out ones
#: (``HELD_OUT_TASKS``), which only run when named. ``TASKS`` holds them all.
TASK_NAMES = OPEN_TASKS
SETTING_NAMES = tuple(SETTINGS)  # the env's ``setting`` argument: "ideal", "realistic"
#: Task name -> its registered env id (the version is the task's: ``ENV_ID_OF["Ricochet"]`` is ``"phyplan/Ricochet-v1"``).
ENV_ID_OF = {name: cls().env_id for name, cls in TASKS.items()}
ENV_IDS = tuple(ENV_ID_OF.values())

for _name, _env_id in ENV_ID_OF.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point="phyplan_envs.registration:make_env", kwargs={"task": _name})



__all__ = ["ENV_IDS", "ENV_ID_OF", "SETTING_NAMES", "__version__", "TASKS", "TASK_NAMES", "TOOL_CATALOG", "PhyPlanEnv",
           "RealismConfig", "TaskDescription", "ToolKind", "BROKEN_TASKS", "HELD_OUT_TASKS", "OPEN_TASKS", "get_task",
           "make_task", "reward", "tool_variant"]
