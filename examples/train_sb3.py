"""Train a stable-baselines3 algorithm on a PhyPlan task, evaluating it as it learns; save and reload it.

    python examples/train_sb3.py --algo ppo --task Launch --total-timesteps 5000 --save runs/ppo_launch.zip
    python examples/train_sb3.py --algo ppo --task Launch --load runs/ppo_launch.zip   # evaluate only
    python examples/train_sb3.py --algo sac --task Bridge --hybrid --total-timesteps 3000
    python examples/train_sb3.py --algo dqn --task Bounce --discrete-actions 500 --total-timesteps 3000

Action views (``phyplan_envs.wrappers``):

- PPO, A2C, SAC, TD3: ``ReferenceTools`` + ``RescaleAction(-1, 1)`` (the task's reference
  construction, its used controls in [-1, 1]); with ``--hybrid``, ``HybridBox`` (tools and
  controls together in one Box(-1, 1)).
- DQN: ``DiscreteActions``: ``--discrete-actions`` fixed random candidates on the reference
  construction (with ``--hybrid``, random valid constructions too), drawn with ``--discrete-seed``.

The observation is the env's dict flattened (goal, last outcome and reward, object start, trials
left). An episode is one context (goal) of ``--max-trials`` trials, and every timestep is one real
MuJoCo trial (10-70 ms), so budgets are small by deep-RL standards. Every ``--eval-every``
timesteps the deterministic policy plays ``--eval-episodes`` fixed contexts and a line is printed:
mean episode return, mean regret (1 - best reward of the episode, the benchmark's measure) and
success rate. A model saved with ``--save`` is reloaded with ``--load`` and the same ``--algo``,
``--task`` and view options.
"""
from __future__ import annotations

import argparse
import dataclasses
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from phyplan_agents.runtime import setup_runtime

setup_runtime()  # this script's first act: before stable-baselines3 imports torch.optim

from gymnasium.wrappers import FlattenObservation, RescaleAction  # noqa: E402
from stable_baselines3 import A2C, DQN, PPO, SAC, TD3  # noqa: E402
from stable_baselines3.common.base_class import BaseAlgorithm  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.save_util import load_from_zip_file  # noqa: E402

import phyplan_envs  # noqa: E402
from phyplan_envs.wrappers import DiscreteActions, HybridBox, ReferenceTools  # noqa: E402

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "a2c": A2C, "sac": SAC, "td3": TD3, "dqn": DQN}
DISCRETE_ALGORITHMS = ("dqn",)  # the others act on a Box view


def env_id_of(task: str) -> str:
    """``"Launch"`` or ``"phyplan/Launch-v0"`` -> the registered env id."""
    if task in phyplan_envs.ENV_IDS:
        return task
    if task in phyplan_envs.TASKS:
        return phyplan_envs.ENV_ID_OF[task]
    raise ValueError(f"unknown task {task!r}; tasks are {list(phyplan_envs.TASK_NAMES)} "
                     f"(or their ids {list(phyplan_envs.ENV_IDS)})")


def make_env(args: argparse.Namespace) -> gym.Env:
    """The task as the chosen algorithm's action view, with a flat observation."""
    env = gym.make(env_id_of(args.task), max_trials=args.max_trials)
    if args.algo in DISCRETE_ALGORITHMS:
        construction = "any" if args.hybrid else "reference"
        env = DiscreteActions(env, n=args.discrete_actions, seed=args.discrete_seed, construction=construction)
    elif args.hybrid:
        env = HybridBox(env)
    else:  # float32 bounds, as the Box's dtype: float64 ones make gymnasium warn of lost precision
        env = RescaleAction(ReferenceTools(env), np.float32(-1.0), np.float32(1.0))
    return FlattenObservation(env)


def algorithm_options(algo: str, total_timesteps: int) -> dict:
    """SB3's defaults, shrunk where they exceed a small budget, so that short runs still train."""
    if algo == "ppo":  # one rollout of 2048 steps would overrun a small budget by far
        n_steps = max(2, min(2048, total_timesteps))
        return {"n_steps": n_steps, "batch_size": min(64, n_steps)}
    if algo in ("sac", "td3", "dqn"):  # start learning within the budget; no 10^6-transition buffer
        options = {"learning_starts": min(100, total_timesteps // 2), "buffer_size": min(1_000_000, total_timesteps)}
        if algo == "dqn":  # the default 10^4 would never update the target network in a short run
            options["target_update_interval"] = max(1, min(10_000, total_timesteps // 10))
        return options
    return {}


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """The deterministic policy on fixed evaluation contexts."""

    mean_return: float
    mean_regret: float  # 1 - the best reward of an episode
    success_rate: float
    episodes: int


def evaluate(model: BaseAlgorithm, env: gym.Env, episodes: int, seed: int) -> Evaluation:
    """Play ``episodes`` contexts (goals drawn with seeds ``seed, seed + 1, ...``, the same at every call)."""
    returns, regrets, successes = [], [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, best, done, terminated = 0.0, -np.inf, False, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, best, done = total + reward, max(best, reward), terminated or truncated
        returns.append(total)
        regrets.append(1.0 - best)
        successes.append(terminated)  # a context ends early only at the goal
    return Evaluation(float(np.mean(returns)), float(np.mean(regrets)), float(np.mean(successes)), episodes)


def report(timesteps: int, evaluation: Evaluation, seconds: float) -> None:
    print(f"timesteps {timesteps:>7d}  eval return {evaluation.mean_return:+8.3f}  "
          f"regret {evaluation.mean_regret:6.3f}  success {100 * evaluation.success_rate:3.0f} %  "
          f"({evaluation.episodes} episodes, {seconds:.1f} s)", flush=True)


class PrintEvaluation(BaseCallback):
    """Evaluate every ``every`` timesteps on a separate env and print one line (no TensorBoard)."""

    def __init__(self, env: gym.Env, every: int, episodes: int, seed: int):
        super().__init__()
        self.env, self.every, self.episodes, self.seed = env, every, episodes, seed
        self.last_evaluated = 0

    def _on_step(self) -> bool:
        if self.num_timesteps - self.last_evaluated >= self.every:
            self.evaluate_now()
        return True

    def evaluate_now(self) -> Evaluation:
        start = time.perf_counter()
        evaluation = evaluate(self.model, self.env, self.episodes, self.seed)
        report(self.num_timesteps, evaluation, time.perf_counter() - start)
        self.last_evaluated = self.num_timesteps
        return evaluation


def positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    parser.add_argument("--algo", choices=ALGORITHMS, default="ppo", help="SB3 algorithm (default: ppo)")
    parser.add_argument("--task", default="Launch", help="task name or env id (default: Launch)")
    parser.add_argument("--total-timesteps", type=positive_int, default=5000,
                        help="training timesteps, one real trial each (default: 5000)")
    parser.add_argument("--hybrid", action="store_true",
                        help="act on tools and controls (HybridBox; DQN: random constructions among the candidates)")
    parser.add_argument("--discrete-actions", type=positive_int, default=1000,
                        help="DQN: number of fixed candidate actions (default: 1000)")
    parser.add_argument("--discrete-seed", type=int, default=0,
                        help="DQN: seed of the candidate draw, part of the model's definition (default: 0)")
    parser.add_argument("--max-trials", type=positive_int, default=5,
                        help="trials per episode (context) (default: 5, the benchmark's budget)")
    parser.add_argument("--eval-every", type=positive_int, default=1000,
                        help="timesteps between evaluations (default: 1000)")
    parser.add_argument("--eval-episodes", type=positive_int, default=5,
                        help="contexts per evaluation (default: 5)")
    parser.add_argument("--seed", type=int, default=0, help="seed of SB3 and the training env (default: 0)")
    parser.add_argument("--save", metavar="PATH", help="save the trained model to PATH (SB3's .zip)")
    parser.add_argument("--load", metavar="PATH", help="evaluate the model saved at PATH instead of training")
    parser.add_argument("--torch-threads", type=positive_int, default=1,
                        help="torch CPU threads; small policies run fastest on one (default: 1)")
    return parser


def saved_model_problem(path: str, algo: str) -> str | None:
    """Why ``path`` cannot be loaded as ``algo``'s model (no such file, or another algorithm's), or None."""
    if not Path(path).is_file():  # SB3 would look for path + ".zip" and report that name instead
        return f"--load {path}: no such file"
    try:
        data, _, _ = load_from_zip_file(path, device="cpu")
    except (ValueError, KeyError, OSError, zipfile.BadZipFile) as error:
        return f"--load {path}: not a stable-baselines3 model ({type(error).__name__}: {error})"
    saved_policy = data.get("policy_class")
    if saved_policy is ALGORITHMS[algo].policy_aliases["MlpPolicy"]:
        return None
    owners = [name for name, algorithm in ALGORITHMS.items() if algorithm.policy_aliases["MlpPolicy"] is saved_policy]
    trained_with = " or ".join(f"--algo {name}" for name in owners) or f"a policy of {saved_policy!r}"
    return f"--load {path} holds a model trained with {trained_with}, not --algo {algo}"


def parse_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    args = parser.parse_args(argv)
    try:
        env_id_of(args.task)
    except ValueError as error:
        parser.error(str(error))
    if args.load and args.save:
        parser.error("--load evaluates a saved model and trains nothing: --save has nothing to save")
    problem = args.load and saved_model_problem(args.load, args.algo)
    if problem:
        parser.error(problem)
    return args


def main(argv: Sequence[str] | None = None) -> Evaluation:
    """Train (or ``--load``) and evaluate; returns the final evaluation."""
    parser = build_parser()
    args = parse_args(parser, argv)
    torch.set_num_threads(args.torch_threads)
    algorithm = ALGORITHMS[args.algo]
    eval_env = make_env(args)
    # Evaluation contexts come from seeds far from the training env's, so they are not trained on.
    eval_seed = args.seed + 1_000_000
    if args.load:
        model = algorithm.load(args.load, device="cpu")
        if model.observation_space != eval_env.observation_space or model.action_space != eval_env.action_space:
            parser.error(f"{args.load} was trained on observations {model.observation_space} and actions "
                         f"{model.action_space}, but these options give {eval_env.observation_space} and "
                         f"{eval_env.action_space}: pass the --algo, --task and view options it was trained with")
        start = time.perf_counter()
        evaluation = evaluate(model, eval_env, args.eval_episodes, eval_seed)
        report(model.num_timesteps, evaluation, time.perf_counter() - start)
        eval_env.close()
        return evaluation
    env = make_env(args)
    print(f"{args.algo.upper()} on {env_id_of(args.task)}: actions {env.action_space}, "
          f"{args.total_timesteps} timesteps", flush=True)
    model = algorithm("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0,
                      **algorithm_options(args.algo, args.total_timesteps))
    callback = PrintEvaluation(eval_env, args.eval_every, args.eval_episodes, eval_seed)
    start = time.perf_counter()
    model.learn(total_timesteps=args.total_timesteps, callback=callback)
    print(f"trained {model.num_timesteps} timesteps in {time.perf_counter() - start:.1f} s", flush=True)
    # An evaluation inside the last rollout saw the policy before that rollout's update: evaluate again.
    evaluation = callback.evaluate_now()
    if args.save:
        model.save(args.save)
        print(f"saved {args.save}")
    env.close()
    eval_env.close()
    return evaluation


if __name__ == "__main__":
    main()
