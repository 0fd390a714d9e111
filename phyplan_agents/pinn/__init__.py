"""Physics-informed dynamics predictors (paper section 5): skill PINNs and the collision skill.

* :mod:`~phyplan_agents.pinn.skills`: what each skill predicts and the ODE that constrains it;
* :mod:`~phyplan_agents.pinn.network`: the shared network form (initial conditions built in);
* :mod:`~phyplan_agents.pinn.training`: ``alpha L_phys + (1 - alpha) L_data``, latent parameters;
* :mod:`~phyplan_agents.pinn.collision`: the impulse law and its effective restitution;
* :mod:`~phyplan_agents.pinn.skill_lab`: the MuJoCo scenes the data come from;
* :mod:`~phyplan_agents.pinn.train`: ``python -m phyplan_agents.pinn.train --skill all``.

Shipped models load with :func:`load_skill` and :func:`load_collision_model`.
"""
from __future__ import annotations

from phyplan_agents.torch_setup import hide_triton_without_gpu

hide_triton_without_gpu()

from phyplan_agents.pinn.collision import CollisionModel  # noqa: E402
from phyplan_agents.pinn.skills import SkillPINN, SkillSpec, slide_spec, swing_spec, throw_spec  # noqa: E402
from phyplan_agents.pinn.storage import WEIGHTS_DIR, load_collision_model, load_skill, save_skill  # noqa: E402

__all__ = ["WEIGHTS_DIR", "CollisionModel", "SkillPINN", "SkillSpec", "load_collision_model", "load_skill",
           "save_skill", "slide_spec", "swing_spec", "throw_spec"]
