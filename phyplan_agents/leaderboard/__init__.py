"""The reports: from result files to the leaderboard, the paper's table and claims, and its figures.

* :mod:`.aggregate`: result files to per-(agent, task) cells and rows, and paired tests;
* :mod:`.report`, :mod:`.plots`: the leaderboard's Markdown, CSV and figures; :mod:`.claims`: the
  paper's headline claims recomputed; :mod:`.paper`: the paper's published figures;
* :mod:`.presets`: the leaderboard's protocols (``quick``, ``paper``);
* :mod:`.cli` (``phyplan-leaderboard``, ``python -m phyplan_agents.leaderboard``), :mod:`.adaptation`
  (the paper's Fig. 11: many trials on one context).

It reads what the evaluation contract (:mod:`phyplan_agents.eval`) writes and runs units through
it; the contract never imports the reports.
"""
