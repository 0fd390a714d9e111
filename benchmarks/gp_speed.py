"""The residual GP's fit and prediction at PhyPlan's sizes: plain torch against the gpytorch model it replaced.

    taskset -c 1 python benchmarks/gp_speed.py --repeats 5

One fit (40 Adam steps, lr 0.1, as ``RewardCorrection`` refits after each trial) and one prediction,
for 1-5 trials in the control dimensions of PhyPlan's constructions (2, 4 and 5 on the dev split) and
prediction batches of the planner's sizes (a few hundred candidates per search call; 4096 as a large
batch), on one torch thread, with

* **gpytorch**: :class:`GpytorchResidualGP`, the earlier implementation of
  :class:`~phyplan_agents.common.gp.ResidualGP`'s GP (gpytorch's ``ExactGP`` through :class:`MaternGP`,
  fitted as :func:`~phyplan_agents.common.gp.map_hyperparameters` fits, predicting with ``fast_pred_var``),
  kept here as the reference (``tests/common/test_gp.py`` checks the two agree; MBPO's outcome GP,
  ``baselines/_gp.py``, ran on the same model and fit);
* **torch**: :func:`~phyplan_agents.common.gp.map_hyperparameters` and
  :class:`~phyplan_agents.common.gp.MaternPosterior`, what ``ResidualGP`` runs.

Both fit the same standardised targets; each time is the median CPU time (``time.process_time``) of
``--repeats`` runs, the two implementations alternating, so that the ratio (gpytorch / torch), not the
absolute times, is what survives a loaded machine.
"""
from __future__ import annotations

import argparse
import statistics
import time
import warnings
from collections.abc import Callable

import gpytorch
import numpy as np
import torch

from phyplan_agents.common.gp import (RESIDUAL_PRIORS, GammaPrior, MaternPosterior, MaternPriors,
                                      map_hyperparameters)

ITERATIONS, LEARNING_RATE = 40, 0.1  # RewardCorrection's refit

# Cholesky up to this many points: gpytorch's default (800) switches to approximate conjugate
# gradients, which are slower and noisier than an exact solve at MBPO's sizes (<= a few 1000).
_MAX_CHOLESKY_SIZE = 10_000


class MaternGP(gpytorch.models.ExactGP):
    """The gpytorch model of :class:`~phyplan_agents.common.gp.MaternPosterior`: constant mean, scaled ARD
    Matern-5/2 kernel, Gamma priors on the lengthscale and the signal variance as ``(concentration, rate)``
    pairs."""

    def __init__(self, x: torch.Tensor, y: torch.Tensor, likelihood: gpytorch.likelihoods.GaussianLikelihood,
                 lengthscale_prior: GammaPrior, outputscale_prior: GammaPrior):
        super().__init__(x, y, likelihood)
        self.mean_module = gpytorch.means.ConstantMean()
        matern = gpytorch.kernels.MaternKernel(nu=2.5, ard_num_dims=x.shape[-1],
                                               lengthscale_prior=gpytorch.priors.GammaPrior(*lengthscale_prior))
        self.covar_module = gpytorch.kernels.ScaleKernel(matern,
                                                         outputscale_prior=gpytorch.priors.GammaPrior(*outputscale_prior))

    def forward(self, x: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))


class GpytorchResidualGP:
    """The gpytorch GP that :class:`~phyplan_agents.common.gp.ResidualGP` (and, with its priors, MBPO's
    outcome GP) ran before plain torch: the reference for the speed and the equality of the torch
    implementation.

    Its priors and noise floor are built in float64: built in gpytorch's default dtype (float32), as
    ``ResidualGP`` and MBPO built them, the noise prior's concentration 1.1 and the floors 1e-5 and
    MBPO's 1e-6 were float32 roundings (off by 2e-8, 2.5e-8 and 2.5e-9 relative), which ``.double()`` keeps.
    """

    def __init__(self, x: torch.Tensor, y: torch.Tensor, priors: MaternPriors, iterations: int, learning_rate: float):
        default_dtype = torch.get_default_dtype()
        torch.set_default_dtype(torch.float64)
        try:
            likelihood = gpytorch.likelihoods.GaussianLikelihood(
                noise_prior=gpytorch.priors.GammaPrior(*priors.noise),
                noise_constraint=gpytorch.constraints.GreaterThan(priors.min_noise))
            self.model = MaternGP(x, y, likelihood, priors.lengthscale, priors.outputscale)
        finally:
            torch.set_default_dtype(default_dtype)
        self._fit_map(iterations, learning_rate)

    def _fit_map(self, iterations: int, learning_rate: float) -> None:
        """``iterations`` Adam steps on the log posterior (marginal likelihood plus the priors) of the
        hyperparameters (the likelihood's included), then evaluation mode."""
        model = self.model
        model.train()
        objective = gpytorch.mlls.ExactMarginalLogLikelihood(model.likelihood, model)
        optimiser = torch.optim.Adam(model.parameters(), lr=learning_rate)  # the likelihood is a submodule
        with gpytorch.settings.max_cholesky_size(_MAX_CHOLESKY_SIZE):
            for _ in range(iterations):
                optimiser.zero_grad()
                loss = -objective(model(*model.train_inputs), model.train_targets)
                loss.backward()
                optimiser.step()
        model.eval()

    def hyperparameters(self) -> dict[str, torch.Tensor]:
        """The fitted lengthscales, signal variance, noise variance and constant mean."""
        model = self.model
        return {"lengthscale": model.covar_module.base_kernel.lengthscale.detach().reshape(-1),
                "outputscale": model.covar_module.outputscale.detach(),
                "noise": model.likelihood.noise.detach().reshape(()),
                "constant": model.mean_module.constant.detach()}

    def mean_and_variance(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The posterior mean and variance of ``f`` at ``x``, as ``ResidualGP.predict`` computed them."""
        with torch.no_grad(), gpytorch.settings.fast_pred_var(), warnings.catch_warnings():
            warnings.simplefilter("ignore", gpytorch.utils.warnings.GPInputWarning)  # predicting at a trial: intended
            posterior = self.model(x)
            return posterior.mean, posterior.variance


def torch_fit_predict(x: torch.Tensor, y: torch.Tensor, queries: torch.Tensor) -> None:
    hyperparameters = map_hyperparameters(x, y, RESIDUAL_PRIORS, ITERATIONS, LEARNING_RATE)
    MaternPosterior(x, y, hyperparameters).mean_and_variance(queries)


def gpytorch_fit_predict(x: torch.Tensor, y: torch.Tensor, queries: torch.Tensor) -> None:
    GpytorchResidualGP(x, y, RESIDUAL_PRIORS, ITERATIONS, LEARNING_RATE).mean_and_variance(queries)


def random_problem(points: int, dims: int, queries: int, rng: np.random.Generator
                   ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Trials at uniform unit-cube controls with standardised residuals, and uniform queries."""
    x = torch.as_tensor(rng.uniform(size=(points, dims)))
    residuals = rng.normal(size=points)
    y = torch.as_tensor((residuals - residuals.mean()) / max(np.sqrt(np.mean(residuals ** 2)), 1e-2))
    return x, y, torch.as_tensor(rng.uniform(size=(queries, dims)))


def median_cpu_seconds(runs: dict[str, Callable[[], None]], repeats: int) -> dict[str, float]:
    """The median CPU seconds of each run, the runs alternating ``repeats`` times."""
    seconds: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.process_time()
            run()
            seconds[name].append(time.process_time() - start)
    return {name: statistics.median(times) for name, times in seconds.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--dims", type=int, nargs="+", default=[2, 4, 5])
    parser.add_argument("--queries", type=int, nargs="+", default=[256, 4096])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)  # as the harness's agent process
    rng = np.random.default_rng(0)
    print(f"{'points':>6} {'dims':>4} {'queries':>7} {'gpytorch ms':>11} {'torch ms':>9} {'ratio':>6}")
    ratios = []
    for queries in args.queries:
        for dims in args.dims:
            for points in args.points:
                x, y, at = random_problem(points, dims, queries, rng)
                seconds = median_cpu_seconds({"gpytorch": lambda: gpytorch_fit_predict(x, y, at),
                                              "torch": lambda: torch_fit_predict(x, y, at)}, args.repeats)
                ratios.append(seconds["gpytorch"] / seconds["torch"])
                print(f"{points:>6} {dims:>4} {queries:>7} {1e3 * seconds['gpytorch']:>11.1f} "
                      f"{1e3 * seconds['torch']:>9.1f} {ratios[-1]:>6.1f}")
    print(f"ratio gpytorch / torch: median {statistics.median(ratios):.1f}, min {min(ratios):.1f}, "
          f"max {max(ratios):.1f}")


if __name__ == "__main__":
    main()
