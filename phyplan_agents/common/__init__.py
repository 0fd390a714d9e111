"""What PhyPlan and the baselines share, below both: the exact GPs and their MAP fit
(:mod:`~phyplan_agents.common.gp`), the GP-UCB correction (:mod:`~phyplan_agents.common.gp_ucb`), the
on-disk cache of trained models (:mod:`~phyplan_agents.common.model_cache`) and the checks of config
fields (:mod:`~phyplan_agents.common.checks`).

It imports the envs' public modules and the evaluation framework, never ``phyplan_agents.phyplan``
or ``baselines`` (``tests/test_layers.py``). Nothing is re-exported here, so that importing the
config checks does not import torch.
"""
