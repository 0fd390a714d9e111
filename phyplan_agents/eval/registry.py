"""The agents the CLI and the leaderboard know, by name.

Adding an agent is one :func:`register` call at the bottom of this file. Entry points are import
strings, so registering never imports the agent (nor torch, nor an LLM client) and the dependency
arrow stays ``baselines -> phyplan_agents``. An agent that cannot run here (a missing package, no
LLM endpoint) still gets its leaderboard row, saying why.
"""
from __future__ import annotations

import dataclasses
import importlib.util
from collections.abc import Callable

from phyplan_agents.eval.agent_process import EntryPoint, load_entry_point

#: Says whether an agent can run on this machine: ``(True, "")`` or ``(False, reason)``.
AvailabilityCheck = Callable[[], tuple[bool, str]]


@dataclasses.dataclass(frozen=True)
class AgentSpec:
    """A registered agent.

    :param name: the CLI and results-folder name, e.g. ``"random"``.
    :param entry_point: ``"module:attribute"`` (or a callable) building the agent with no arguments.
    :param summary: one line for the leaderboard and ``--help``.
    :param paper_name: the agent's row in the paper's Table 1, if it has one.
    :param fit_budget: real trials ``fit`` may spend (agents that train).
    :param requires: Python packages the agent imports; missing ones make it unavailable.
    :param availability: an extra check, ``"module:function"`` or a callable returning
        ``(available, reason)`` (e.g. whether an LLM endpoint is configured).
    """

    name: str
    entry_point: EntryPoint
    summary: str
    paper_name: str | None = None
    fit_budget: int = 0
    requires: tuple[str, ...] = ()
    availability: str | AvailabilityCheck | None = None

    def check_available(self) -> tuple[bool, str]:
        """``(True, "")`` if the agent can run here, else ``(False, why not)``."""
        missing = [package for package in self.requires if importlib.util.find_spec(package) is None]
        if missing:
            return False, f"needs the Python package(s) {', '.join(missing)}"
        if self.availability is None:
            return True, ""
        try:
            check = load_entry_point(self.availability)
        except ImportError as error:
            return False, f"cannot import {self.availability!r}: {error}"
        return check()


AGENTS: dict[str, AgentSpec] = {}


def register(name: str, entry_point: EntryPoint, summary: str, **options) -> AgentSpec:
    """Register an agent under ``name`` (see :class:`AgentSpec` for the options)."""
    if name in AGENTS:
        raise ValueError(f"an agent named {name!r} is already registered")
    AGENTS[name] = AgentSpec(name, entry_point, summary, **options)
    return AGENTS[name]


def get_agent(name: str) -> AgentSpec:
    """The registered agent ``name``; raises ``ValueError`` listing the known ones."""
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}; registered agents are {sorted(AGENTS)}")
    return AGENTS[name]


register("random", "baselines.random_agent:RandomAgent", paper_name="Random",
         summary="uniform random controls on the task's reference construction")
register("random-tools", "baselines.random_agent:RandomToolsAgent",
         summary="a uniformly random valid construction and uniform random controls each trial")
register("llm", "baselines.llm.agent:LLMAgent", paper_name="LLM", requires=("openai",),
         availability="baselines.llm.config:endpoint_availability",
         summary="an OpenAI-compatible chat model proposes the controls of the reference construction "
                 "from the task description and per-trial miss feedback")
register("llm-tools", "baselines.llm.agent:LLMToolsAgent", requires=("openai",),
         availability="baselines.llm.config:endpoint_availability",
         summary="the LLM baseline that also chooses the construction (tools per slot, material choices)")
# The learning control selectors train on random real trials. Their configs default to the paper's
# 1000 real samples; the registry's budget of 200 keeps the quick leaderboard to a few minutes
# (docs/baselines.md); `--fit-budget 1000` (or a UnitSpec with fit_budget=1000) runs the paper's setting.
register("dqn", "baselines.dqn_agent:DQNAgent", paper_name="DQN", fit_budget=200, requires=("torch", "gpytorch"),
         summary="PHYRE-style Q(goal, controls) network on random real trials; best of 1000 random controls by "
                 "Q + GP-UCB")
register("ppo", "baselines.ppo_agent:PPOAgent", paper_name="PPO", fit_budget=200,
         requires=("torch", "gpytorch", "stable_baselines3"),
         summary="stable-baselines3 PPO on the reference construction; best of 1000 policy samples by GP-UCB")
register("mbpo", "baselines.mbpo_agent:MBPOAgent", paper_name="MBPO", fit_budget=200, requires=("torch", "gpytorch"),
         summary="PILCO-style policy trained through a GP outcome model of random real trials; GP adaptation "
                 "in each context")
register("phyplan", "phyplan_agents.phyplan.agent:PhyPlanAgent", paper_name="PhyPlan", requires=("torch", "gpytorch"),
         summary="GFlowNet top-3 constructions, soft-adaptive MCTS controls on the PINN proxy, GP-UCB reward correction")
register("phyplan-noadapt", "phyplan_agents.phyplan.agent:PhyPlanNoAdaptAgent", requires=("torch", "gpytorch"),
         summary="PhyPlan without the GP correction (paper Fig. 11 ablation)")
register("phyplan-convmcts", "phyplan_agents.phyplan.agent:PhyPlanConvMCTSAgent", requires=("torch", "gpytorch"),
         summary="PhyPlan with mean-backup (conventional) MCTS (paper Fig. 12 ablation)")
register("mcts-tool-control", "baselines.mcts_tool_control:MCTSToolControlAgent", paper_name="MCTS Tool+Control",
         requires=("torch", "gpytorch"),
         summary="outer MCTS over the construction (2 iterations) instead of the GFlowNet, then PhyPlan's controls")
