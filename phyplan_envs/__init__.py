"""phyplan_envs: the five PhyPlan physical-reasoning tasks as MuJoCo Gymnasium environments.

``import phyplan_envs`` registers ``phyplan/<Task>-v0`` for Launch, Slide, Bounce, Bridge and
Ricochet; ``gymnasium.make("phyplan/Launch-v0")`` then builds one.
"""
from __future__ import annotations

import os

# Headless machines have no display: render offscreen with EGL unless the user chose a backend.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"

import gymnasium as gym  # noqa: E402

from phyplan_envs._version import __version__  # noqa: E402
from phyplan_envs.catalog import TOOL_CATALOG, ToolKind, tool_variant  # noqa: E402
from phyplan_envs.description import TaskDescription, reward  # noqa: E402
from phyplan_envs.env import PhyPlanEnv  # noqa: E402
from phyplan_envs.tasks import TASKS  # noqa: E402

TASK_NAMES = tuple(TASKS)
ENV_IDS = tuple(f"phyplan/{name}-v{cls.version}" for name, cls in TASKS.items())

for _name, _cls in TASKS.items():
    _env_id = f"phyplan/{_name}-v{_cls.version}"
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point="phyplan_envs.env:PhyPlanEnv", kwargs={"task": _name})

__all__ = ["ENV_IDS", "TASKS", "TASK_NAMES", "TOOL_CATALOG", "PhyPlanEnv", "TaskDescription", "ToolKind",
           "reward", "tool_variant"]
