"""Training a skill PINN: ``alpha L_phys + (1 - alpha) L_data``, full batch, Adam with step decay.

Defaults follow docs/algorithms.md section 2 (from the released models): alpha = 0.5, Adam at 5e-4
decayed by 0.978 every 210 steps, 20k steps, a fixed set of 2000 collocation points; latent
parameters (Fig. 3a) have their own Adam at 2.1e-3. Both loss terms are dimensionless: the
residual is divided by the skill's acceleration scale (g / L or g) and the data error by its state
scale, so that alpha weighs comparable quantities.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch

from phyplan_agents.phyplan.pinn.skill_models import Inputs, SkillPINN, SkillSpec


@dataclasses.dataclass
class TrainingConfig:
    """Hyper-parameters of one training run."""

    steps: int = 20_000
    """full-batch optimisation steps"""
    learning_rate: float = 5e-4
    """Adam learning rate of the network"""
    decay_every: int = 210
    """steps between learning-rate decays"""
    decay: float = 0.978
    """learning-rate factor at each decay"""
    alpha: float = 0.5
    """weight of the physics loss (1 - alpha on the data loss); 0 gives a purely data-driven fit"""
    n_collocation: int = 2000
    """collocation points (sampled once, uniform in the skill's domain)"""
    latent_learning_rate: float = 2.1e-3
    """Adam learning rate of the latent parameters"""
    seed: int = 0
    """seeds the network initialisation and the collocation points"""
    log_every: int = 500
    """steps between entries of the training history"""


@dataclasses.dataclass
class Dataset:
    """Observed states of a skill: ``inputs`` (``t`` and the network inputs) and ``state`` (M, K)."""

    inputs: Inputs
    state: torch.Tensor

    @classmethod
    def from_arrays(cls, spec: SkillSpec, arrays: dict[str, np.ndarray], rows: np.ndarray | None = None) -> "Dataset":
        """Pick the columns ``spec`` needs from a skill-lab dataset (optionally only ``rows``)."""
        index = slice(None) if rows is None else rows
        inputs = {name: torch.as_tensor(arrays[name][index], dtype=torch.float32) for name in ("t", *spec.inputs)}
        state = torch.stack([torch.as_tensor(arrays[name][index], dtype=torch.float32) for name in spec.outputs], 1)
        return cls(inputs, state)

    def __len__(self) -> int:
        return len(self.state)


@dataclasses.dataclass
class LossRecord:
    """One entry of a training history."""

    step: int
    physics: float
    data: float
    learning_rate: float
    latent: dict[str, float]


def collocation_over(dataset: Dataset, n: int, generator: torch.Generator, t_max: float | None = None) -> Inputs:
    """Collocation points for a model of particular observed motions rather than of a whole domain.

    Inputs of random data rows, t uniform up to ``t_max`` (default: the last observed t). Used by
    the latent mode (the motion observed) and the extrapolation study (beyond it).
    """
    rows = torch.randint(len(dataset), (n,), generator=generator)
    points = {name: values[rows] for name, values in dataset.inputs.items() if name != "t"}
    horizon = float(dataset.inputs["t"].max()) if t_max is None else t_max
    points["t"] = torch.rand(n, generator=generator) * horizon
    return points


def data_loss(model: SkillPINN, dataset: Dataset) -> torch.Tensor:
    """Mean squared error of the predicted state, in units of the skill's state scale."""
    return (((model(dataset.inputs) - dataset.state) / model.spec.state_scale) ** 2).mean()


def physics_loss(model: SkillPINN, collocation: Inputs) -> torch.Tensor:
    """Mean squared (dimensionless) ODE residual at the collocation points."""
    return (model.residual(collocation) ** 2).mean()


def train(model: SkillPINN, dataset: Dataset, config: TrainingConfig = TrainingConfig(),
          collocation: Inputs | None = None) -> list[LossRecord]:
    """Fit ``model`` to ``dataset`` under its physics; returns the loss history.

    :param collocation: fixed collocation points; by default ``config.n_collocation`` points
        sampled uniformly in the skill's domain (latent parameters at their initial values).
    """
    generator = torch.Generator().manual_seed(config.seed)
    if collocation is None and config.alpha > 0:
        latent = {k: v.detach() for k, v in model.latent.items()}
        collocation = model.spec.sample_collocation(config.n_collocation, generator, latent)
    groups = [{"params": list(model.net.parameters()), "lr": config.learning_rate}]
    if len(model.latent):
        groups.append({"params": list(model.latent.parameters()), "lr": config.latent_learning_rate})
    optimiser = torch.optim.Adam(groups)
    # Only the network's learning rate decays; the latent parameters keep theirs.
    decays = [lambda step: config.decay ** (step // config.decay_every)] + [lambda step: 1.0] * (len(groups) - 1)
    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, decays)
    history = []
    for step in range(config.steps + 1):
        optimiser.zero_grad()
        loss_data = data_loss(model, dataset)
        loss_physics = physics_loss(model, collocation) if config.alpha > 0 else torch.zeros(())
        loss = config.alpha * loss_physics + (1 - config.alpha) * loss_data
        if step % config.log_every == 0 or step == config.steps:
            history.append(LossRecord(step, loss_physics.item(), loss_data.item(), optimiser.param_groups[0]["lr"],
                                      {k: v.item() for k, v in model.latent.items()}))
        if step == config.steps:
            break
        loss.backward()
        optimiser.step()
        schedule.step()
    return history


def rms_error(model: SkillPINN, dataset: Dataset) -> float:
    """Root mean square error of the predicted state on ``dataset`` (state units)."""
    with torch.no_grad():
        return math.sqrt(float(((model(dataset.inputs) - dataset.state) ** 2).mean()))


def rms_residual(model: SkillPINN, points: Inputs) -> float:
    """Root mean square of the ODE residual (acceleration units) at ``points``."""
    return math.sqrt(physics_loss(model, points).item()) * model.spec.acceleration_scale
