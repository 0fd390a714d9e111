"""The evaluation framework: agent protocol, harness, agent process, executors, results, registry, CLIs.

* :mod:`.protocol`, :mod:`.harness`, :mod:`.agent_process`, :mod:`.executors`, :mod:`.results`: running agents;
* :mod:`.registry`: the ``phyplan.agents`` entry points, and ``module:Class`` paths;
* :mod:`.aggregate`, :mod:`.report`, :mod:`.plots`, :mod:`.paper`: from result files to the leaderboard;
* :mod:`.provenance`: the versions every result file records;
* :mod:`.evaluate` (``phyplan-eval``), :mod:`.leaderboard` (``phyplan-leaderboard``), :mod:`.cli` (their
  shared options).

It depends on ``phyplan_envs`` only; it names no agent.
"""
