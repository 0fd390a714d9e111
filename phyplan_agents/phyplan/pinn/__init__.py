"""Physics-informed dynamics predictors (paper section 5): skill PINNs and the collision skill.

* :mod:`~phyplan_agents.phyplan.pinn.skill_models`: what each skill predicts and the ODE that constrains it;
* :mod:`~phyplan_agents.phyplan.pinn.network`: the shared network form (initial conditions built in);
* :mod:`~phyplan_agents.phyplan.pinn.training`: ``alpha L_phys + (1 - alpha) L_data``, latent parameters;
* :mod:`~phyplan_agents.phyplan.pinn.collision`: the impulse law and its effective restitution;
* :mod:`~phyplan_agents.phyplan.pinn.lab.skill_scenes`: the MuJoCo scenes the data come from;
* :mod:`~phyplan_agents.phyplan.pinn.lab.train`: ``python -m phyplan_agents.phyplan.pinn.lab.train --skill all``.

Shipped models load with :func:`load_skill` and :func:`load_collision_model`.
"""
from __future__ import annotations

from phyplan_agents.phyplan.pinn.collision import CollisionModel
from phyplan_agents.phyplan.pinn.skill_models import SkillPINN, SkillSpec, slide_spec, swing_spec, throw_spec
from phyplan_agents.phyplan.pinn.storage import WEIGHTS_DIR, load_collision_model, load_skill, save_skill

__all__ = ["WEIGHTS_DIR", "CollisionModel", "SkillPINN", "SkillSpec", "load_collision_model", "load_skill",
           "save_skill", "slide_spec", "swing_spec", "throw_spec"]
