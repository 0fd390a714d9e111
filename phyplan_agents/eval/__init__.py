"""The evaluation framework: agent protocol, harness, agent process, executors, results, registry, CLIs.

* :mod:`.protocol`, :mod:`.harness`, :mod:`.agent_process`, :mod:`.executors`, :mod:`.results`: running agents;
* :mod:`.registry`: the ``phyplan.agents`` entry points, and ``module:Class`` paths;
* :mod:`.aggregate`, :mod:`.report`, :mod:`.plots`, :mod:`.paper`, :mod:`.claims`: from result files to
  the leaderboard and the paper's headline claims;
* :mod:`.presets`: the leaderboard's protocols (``quick``, ``paper``);
* :mod:`.provenance`, :mod:`.configuration`: the versions, and the agent's configuration and its hash,
  that every result file records;
* :mod:`.evaluate` (``phyplan-eval``), :mod:`.leaderboard` (``phyplan-leaderboard``), :mod:`.cli` (their
  shared options), :mod:`.adaptation` (the paper's Fig. 11: many trials on one context).

It depends on ``phyplan_envs`` only; it names no agent.
"""
