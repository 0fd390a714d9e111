"""The residual GP's fit and prediction at PhyPlan's sizes: plain torch against the gpytorch model it replaced.

    taskset -c 1 python benchmarks/gp_speed.py --repeats 5

One fit (40 Adam steps, lr 0.1, as ``RewardCorrection`` refits after each trial) and one prediction,
for 1-5 trials in the control dimensions of PhyPlan's constructions (2, 4 and 5 on the dev split) and
prediction batches of the planner's sizes (a few hundred candidates per search call; 4096 as a large
batch), on one torch thread, with

* **gpytorch**: :class:`GpytorchResidualGP`, the earlier implementation of
  :class:`~phyplan_agents.common.gp.ResidualGP`'s GP (gpytorch's ``ExactGP`` through
  :class:`~phyplan_agents.common.gp.MaternGP` and :func:`~phyplan_agents.common.gp.fit_map`, predicting with
  ``fast_pred_var``), kept here as the reference (``tests/common/test_gp.py`` checks the two agree);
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

from phyplan_agents.common.gp import (RESIDUAL_PRIORS, MaternGP, MaternPosterior, MaternPriors, fit_map,
                                      map_hyperparameters)

ITERATIONS, LEARNING_RATE = 40, 0.1  # RewardCorrection's refit


class GpytorchResidualGP:
    """The gpytorch GP that :class:`~phyplan_agents.common.gp.ResidualGP` ran before plain torch:
    the reference for the speed and the equality of the torch implementation.

    Its priors and noise floor are built in float64: built in gpytorch's default dtype (float32), as
    ``ResidualGP`` built them, the noise prior's concentration 1.1 and the floor 1e-5 were float32
    roundings (off by 2e-8 and 2.5e-8 relative), which ``.double()`` keeps.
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
        fit_map(self.model, iterations, learning_rate)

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
