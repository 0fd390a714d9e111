"""The evaluation framework: agent protocol, harness, agent process, executors, results, registry, CLIs.

It depends on ``phyplan_envs`` only; it names no agent (agents register through the
``phyplan.agents`` entry-point group, or are given as ``module:Class``).
"""
