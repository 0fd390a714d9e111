"""phyplan_agents: the agent protocol, the evaluation harness, the leaderboard, and PhyPlan.

The public surface an agent author needs:

- :class:`Agent`, :class:`AgentCapabilities`: the protocol (``reset``/``act``/``observe``, optional ``fit``);
- :class:`TaskDescription`: what an agent may know about a task (``env.unwrapped.description``);
- :class:`ConstructionControls`: the controls a construction uses, for control-only agents;
- :class:`AgentSpec`: what a ``phyplan.agents`` entry point names, making an agent known to
  ``phyplan-eval`` and ``phyplan-leaderboard`` (:func:`register` does it for one process);
- :class:`UnitSpec`, :func:`run_unit`, :func:`run_sweep`, :func:`context_goal`: evaluate from Python.

The contract lives in :mod:`phyplan_agents.eval`, the reports built on it in
:mod:`phyplan_agents.leaderboard`. See ``docs/leaderboard.md``.
"""
from phyplan_envs._version import __version__
from phyplan_envs.description import TaskDescription
from phyplan_agents.eval.contexts import context_goal
from phyplan_agents.eval.harness import UnitSpec, run_sweep, run_unit
from phyplan_agents.eval.protocol import (Action, Agent, AgentCapabilities, AgentProtocolError, ConstructionControls,
                                          EnvFactory, Observation)
from phyplan_agents.eval.registry import AgentSpec, agent_names, get_agent, register, registered_agents

__all__ = ["Action", "Agent", "AgentCapabilities", "AgentProtocolError", "AgentSpec", "ConstructionControls",
           "EnvFactory", "Observation", "TaskDescription", "UnitSpec", "agent_names", "context_goal", "get_agent",
           "register", "registered_agents", "run_sweep", "run_unit"]
