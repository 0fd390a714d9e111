"""Fig. 10a: a PINN extrapolates a swing far beyond its data; a purely data-driven fit does not.

    python examples/pinn_extrapolation.py --out-dir results/pinn_study

A pendulum (the tasks' L = 0.3 m) is released from rest in a MuJoCo skill lab and recorded for
1 s (about one period). Both models see the same 25 states from the first 0.3 s (a quarter swing).
The PINN also gets the swing ODE on 1200 collocation points over the whole second; the data-driven
model is the same network (same initial-condition form, so it starts right) trained with
alpha = 0, data only.
Writes ``pinn_extrapolation.png`` (error vs time) and prints the mean errors inside and beyond the
data window.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from phyplan_agents.phyplan.pinn import SkillPINN, swing_spec
from phyplan_agents.phyplan.pinn.lab import skill_scenes
from phyplan_agents.phyplan.pinn.training import Dataset, TrainingConfig, collocation_over, train


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("results/pinn_study"))
    parser.add_argument("--theta0", type=float, default=1.2, help="release angle, rad")
    parser.add_argument("--horizon", type=float, default=1.0, help="s recorded and predicted (about one period)")
    parser.add_argument("--data-window", type=float, default=0.3, help="s of early data the models see")
    parser.add_argument("--points", type=int, default=25, help="data points in the window")
    parser.add_argument("--steps", type=int, default=6000)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = swing_spec(t_max=args.horizon)
    recorded = skill_scenes.record_swing(theta0s=np.array([args.theta0]), duration=args.horizon)
    early = np.flatnonzero(recorded["t"] <= args.data_window)
    rows = early[np.linspace(0, len(early) - 1, args.points).round().astype(int)]
    data = Dataset.from_arrays(spec, recorded, rows)
    everything = Dataset.from_arrays(spec, recorded)

    errors = {}
    for label, alpha in (("PINN (alpha = 0.5)", 0.5), ("data-driven (alpha = 0)", 0.0)):
        torch.manual_seed(0)
        model = SkillPINN(spec)
        config = TrainingConfig(steps=args.steps, alpha=alpha, n_collocation=1200, log_every=args.steps)
        collocation = collocation_over(data, config.n_collocation, torch.Generator().manual_seed(0), args.horizon)
        train(model, data, config, collocation if alpha > 0 else None)
        with torch.no_grad():
            errors[label] = (model(everything.inputs) - everything.state).abs()[:, 0].numpy()

    t = recorded["t"]
    args.out_dir.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(6, 3.5))
    for label, error in errors.items():
        axis.semilogy(t, np.maximum(error, 1e-6), label=label)
        inside, beyond = error[t <= args.data_window].mean(), error[t > args.data_window].mean()
        print(f"{label}: mean |error| {inside:.2e} rad in the data window, {beyond:.2e} rad beyond it")
    axis.axvspan(0, args.data_window, color="0.9", label="data window")
    axis.set_xlabel("t (s)")
    axis.set_ylabel("|theta - theta_MuJoCo| (rad)")
    axis.set_title(f"Swing from {args.theta0} rad: extrapolation")
    axis.legend(fontsize=8)
    figure.tight_layout()
    path = args.out_dir / "pinn_extrapolation.png"
    figure.savefig(path, dpi=150)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
