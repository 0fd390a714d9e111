"""The batched proxy simulator (paper eq. 3): skills cascaded by interaction logic read off the scene.

    from phyplan_agents.phyplan.proxy import make_proxy
    proxy = make_proxy(env.unwrapped.description)
    rewards = proxy.rewards(tools, controls, goal)   # (N,) for N candidate actions at once

See :class:`~phyplan_agents.phyplan.proxy.base.Proxy` for the interface,
:class:`~phyplan_agents.phyplan.proxy.composed.ComposedProxy` for the chain of interactions it
builds from the description, and ``docs/proxy.md`` for what it covers, its measured accuracy and speed.
"""
from __future__ import annotations

from phyplan_agents.phyplan.proxy.base import Proxy
from phyplan_agents.phyplan.proxy.composed import ComposedProxy
from phyplan_agents.phyplan.proxy.skill_set import SkillSet
from phyplan_envs.description import TaskDescription


def make_proxy(description: TaskDescription, skills: SkillSet | None = None) -> Proxy:
    """The proxy of the scene ``description`` describes; ``ValueError`` (one line naming the missing
    interaction) if the interaction chain cannot model it."""
    return ComposedProxy(description, skills)


__all__ = ["ComposedProxy", "Proxy", "SkillSet", "make_proxy"]
