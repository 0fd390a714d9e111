"""Reproduce the shipped skill models from scratch: record skill-lab data, train, save.

    python -m phyplan_agents.phyplan.pinn.lab.train --skill all            # swing, slide, throw, collision
    python -m phyplan_agents.phyplan.pinn.lab.train --skill swing --steps 5000 --out-dir /tmp/weights

Each PINN is trained on 80 % of its skill-lab trajectories (2000 sampled states) and scored on the
other 20 %; the metrics (held-out RMS error, RMS residual, training time) are stored with the weights.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import torch

from phyplan_agents.phyplan.pinn.lab import skill_scenes
from phyplan_agents.phyplan.pinn.collision import CollisionModel
from phyplan_agents.phyplan.pinn.skill_models import SPEC_FACTORIES, SkillPINN
from phyplan_agents.phyplan.pinn.storage import WEIGHTS_DIR, save_skill
from phyplan_agents.phyplan.pinn.training import Dataset, TrainingConfig, rms_error, rms_residual, train

PINN_SKILLS = ("swing", "slide", "throw")
TEST_FRACTION = 0.2


def split_trajectories(arrays: dict[str, np.ndarray], n_train_samples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices: ``n_train_samples`` states of the training trajectories, every test-trajectory state."""
    trajectories = arrays["trajectory"]
    n_test = max(1, round(TEST_FRACTION * (trajectories.max() + 1)))
    test_mask = trajectories > trajectories.max() - n_test
    train_rows = np.flatnonzero(~test_mask)
    rng = np.random.default_rng(seed)
    if len(train_rows) > n_train_samples:
        train_rows = np.sort(rng.choice(train_rows, n_train_samples, replace=False))
    return train_rows, np.flatnonzero(test_mask)


def train_skill(name: str, config: TrainingConfig, cache_dir: Path, n_train_samples: int = 2000) -> tuple[SkillPINN, dict]:
    """Train the PINN of skill ``name`` on its skill-lab dataset; returns it with its metrics."""
    spec = SPEC_FACTORIES[name]()
    arrays = skill_scenes.load_dataset(name, cache_dir)
    train_rows, test_rows = split_trajectories(arrays, n_train_samples, config.seed)
    torch.manual_seed(config.seed)
    model = SkillPINN(spec)
    started = time.perf_counter()
    history = train(model, Dataset.from_arrays(spec, arrays, train_rows), config)
    seconds = time.perf_counter() - started
    fresh_points = spec.sample_collocation(4000, torch.Generator().manual_seed(config.seed + 1))
    metrics = {
        "steps": config.steps, "train_seconds": round(seconds, 1), "train_samples": len(train_rows),
        "test_rms_error": rms_error(model, Dataset.from_arrays(spec, arrays, test_rows)),
        "rms_residual": rms_residual(model, fresh_points),
        "final_loss": dataclasses.asdict(history[-1]),
    }
    return model, metrics


def fit_collision(cache_dir: Path) -> CollisionModel:
    """The collision model from the skill lab's head-on impacts and pendulum strikes."""
    return CollisionModel.fit(skill_scenes.load_dataset("impact", cache_dir), skill_scenes.load_dataset("strike", cache_dir),
                              source=skill_scenes.contact_source())


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skill", choices=[*PINN_SKILLS, "collision", "all"], default="all")
    parser.add_argument("--steps", type=int, default=TrainingConfig.steps, help="optimisation steps per PINN")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache-dir", type=Path, default=skill_scenes.default_cache_dir(),
                        help="skill-lab datasets (recorded there when missing)")
    parser.add_argument("--out-dir", type=Path, default=WEIGHTS_DIR, help="where the weights are written")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    skills = [*PINN_SKILLS, "collision"] if args.skill == "all" else [args.skill]
    for name in skills:
        if name == "collision":
            fit_collision(args.cache_dir).to_json(args.out_dir / "collision.json")
            print(f"collision -> {args.out_dir / 'collision.json'}")
            continue
        config = TrainingConfig(steps=args.steps, seed=args.seed, log_every=max(1, args.steps // 20))
        model, metrics = train_skill(name, config, args.cache_dir)
        save_skill(model, args.out_dir / f"{name}.pt", metrics)
        print(f"{name}: held-out RMS error {metrics['test_rms_error']:.2e}, RMS residual "
              f"{metrics['rms_residual']:.2e}, {metrics['train_seconds']} s -> {args.out_dir / (name + '.pt')}")


if __name__ == "__main__":
    main()
