"""Baseline agents, one short file each (the LLM baseline, the package ``baselines.llm``, one file per part);
``baselines.specs`` names them to the ``phyplan.agents`` entry points."""
