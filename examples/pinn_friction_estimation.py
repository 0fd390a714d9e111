"""Fig. 10b: the latent-parameter PINN estimates a surface's friction from observed slides.

    python examples/pinn_friction_estimation.py --out-dir results/pinn_study

For each true pair friction, a MuJoCo skill lab records the tasks' puck sliding from three speeds
(1.5, 2.5, 3.5 m/s) while it moves. A PINN (t, v0) -> s with mu a trainable scalar (initialised at
0.25, its own Adam at 2.1e-3) is fitted to those states under s'' + mu g = 0; its final mu is the
estimate. Writes ``pinn_friction_estimation.png`` (estimate vs truth) and prints the table.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from phyplan_agents.phyplan.pinn import SkillPINN, slide_spec
from phyplan_agents.phyplan.pinn.lab import skill_scenes
from phyplan_agents.phyplan.pinn.training import Dataset, TrainingConfig, collocation_over, train


def estimate_friction(true_friction: float, speeds: tuple[float, ...], steps: int, seed: int = 0) -> float:
    """Latent-mode estimate of the friction of MuJoCo slides with ``true_friction``."""
    spec = slide_spec(latent_friction=True)
    recorded = skill_scenes.record_slide(mus=np.full(len(speeds), true_friction), v0s=np.array(speeds))
    data = Dataset.from_arrays(spec, recorded)
    torch.manual_seed(seed)
    model = SkillPINN(spec)
    config = TrainingConfig(steps=steps, n_collocation=1200, log_every=steps, seed=seed)
    train(model, data, config, collocation_over(data, config.n_collocation, torch.Generator().manual_seed(seed)))
    return model.latent["mu"].item()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("results/pinn_study"))
    parser.add_argument("--frictions", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5, 0.6])
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    estimates = []
    for mu in args.frictions:
        estimates.append(estimate_friction(mu, (1.5, 2.5, 3.5), args.steps))
        print(f"true mu {mu:.3f}  estimated {estimates[-1]:.4f}  error {estimates[-1] - mu:+.4f}", flush=True)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(4, 4))
    line = [min(args.frictions) - 0.05, max(args.frictions) + 0.05]
    axis.plot(line, line, color="0.6", linestyle="--", label="estimate = truth")
    axis.plot(args.frictions, estimates, "o", label="latent-mode PINN")
    axis.set_xlabel("true pair friction")
    axis.set_ylabel("estimated friction")
    axis.set_title("Friction estimation (sliding)")
    axis.legend(fontsize=8)
    figure.tight_layout()
    path = args.out_dir / "pinn_friction_estimation.png"
    figure.savefig(path, dpi=150)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
