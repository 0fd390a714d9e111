"""The evaluation contract: what an agent implements, how it is run, and what a run writes.

* :mod:`.contexts`: the splits, the context stream's seed, and each context's goal and seeds;
* :mod:`.protocol`, :mod:`.agent_process`, :mod:`.executors`, :mod:`.harness`: the agent protocol,
  the agent's own process, where units run, and the trial loop;
* :mod:`.results`: where result files live (the one owner of their layout), what a trial writes
  (:class:`~.results.TrialRecord`), and reading and writing them;
* :mod:`.registry`: the ``phyplan.agents`` entry points, and ``module:Class`` paths;
* :mod:`.provenance`, :mod:`.configuration`: the versions, and the agent's configuration and its hash,
  that every result file records;
* :mod:`.evaluate` (``phyplan-eval``), :mod:`.cli` (the options it shares with ``phyplan-leaderboard``).

It depends on ``phyplan_envs`` only; it names no agent, and the reports (:mod:`phyplan_agents.leaderboard`)
build on it, never the reverse.
"""
