"""Where the trained skill models live and how they are saved and loaded.

The package ships ``weights/swing.pt``, ``weights/slide.pt``, ``weights/throw.pt`` (a few KB each:
the network's state dict, its size and its training metrics) and ``weights/collision.json``;
``python -m phyplan_agents.phyplan.pinn.lab.train --skill all`` reproduces them.
"""
from __future__ import annotations

from pathlib import Path

import torch

from phyplan_agents.phyplan.pinn.collision import CollisionModel
from phyplan_agents.phyplan.pinn.skill_models import SPEC_FACTORIES, SkillPINN

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
#: The files a skill set loads from its weights folder (:meth:`~phyplan_agents.phyplan.proxy.SkillSet.load`).
SKILL_FILES = ("swing.pt", "slide.pt", "throw.pt", "collision.json")


def skill_files(weights_dir: Path = WEIGHTS_DIR) -> tuple[Path, ...]:
    """The paths of the files a skill set loads from ``weights_dir`` (an agent's ``weights()``)."""
    return tuple(Path(weights_dir) / name for name in SKILL_FILES)


def save_skill(model: SkillPINN, path: Path, metrics: dict | None = None) -> None:
    """Save a trained skill PINN (state dict, network size, metrics) to ``path``."""
    first = model.net.mlp[0]
    payload = {"skill": model.spec.name, "hidden": first.out_features,
               "depth": sum(isinstance(m, torch.nn.Tanh) for m in model.net.mlp),
               "state_dict": model.state_dict(), "metrics": metrics or {}}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(payload, path)


def load_skill(name: str, weights_dir: Path = WEIGHTS_DIR, dtype: torch.dtype = torch.float64) -> SkillPINN:
    """The trained PINN of skill ``name`` ("swing", "slide", "throw"), in eval mode."""
    payload = torch.load(Path(weights_dir) / f"{name}.pt", weights_only=True)
    model = SkillPINN(SPEC_FACTORIES[payload["skill"]](), payload["hidden"], payload["depth"])
    model.load_state_dict(payload["state_dict"])
    model.metrics = payload["metrics"]
    return model.to(dtype).eval()


def load_collision_model(weights_dir: Path = WEIGHTS_DIR) -> CollisionModel:
    """The shipped collision model (effective restitution and contact duration tables)."""
    return CollisionModel.from_json(Path(weights_dir) / "collision.json")
