"""The batched proxy simulator (paper eq. 3): skills cascaded by interaction logic, per task.

    from phyplan_agents.phyplan.proxy import make_proxy
    proxy = make_proxy(env.unwrapped.description)
    rewards = proxy.rewards(tools, controls, goal)   # (N,) for N candidate actions at once

See :class:`~phyplan_agents.phyplan.proxy.base.Proxy` for the interface and ``docs/proxy.md`` for the
interaction logic of each task and its measured accuracy and speed.
"""
from __future__ import annotations

from phyplan_agents.phyplan.proxy.airborne import BounceProxy, PillarLaunchProxy, RicochetProxy
from phyplan_agents.phyplan.proxy.base import Proxy
from phyplan_agents.phyplan.proxy.skill_set import SkillSet
from phyplan_agents.phyplan.proxy.sliding import BridgeProxy, SlideProxy
from phyplan_envs.description import TaskDescription

PROXIES: dict[str, type[Proxy]] = {
    "Launch": PillarLaunchProxy, "Ricochet": RicochetProxy, "Bounce": BounceProxy,
    "Slide": SlideProxy, "Bridge": BridgeProxy,
}


def make_proxy(description: TaskDescription, skills: SkillSet | None = None) -> Proxy:
    """The proxy of the task ``description`` describes (its ``name`` picks the interaction logic)."""
    if description.name not in PROXIES:
        raise ValueError(f"no proxy for task {description.name!r}; proxies exist for {sorted(PROXIES)}")
    return PROXIES[description.name](description, skills)


__all__ = ["PROXIES", "BounceProxy", "BridgeProxy", "PillarLaunchProxy", "Proxy", "RicochetProxy", "SkillSet",
           "SlideProxy", "make_proxy"]
