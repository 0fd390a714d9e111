"""Command-line pieces shared by ``phyplan-eval`` and ``phyplan-leaderboard``."""
from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from typing import Any

import phyplan_envs
from phyplan_agents.eval import provenance, results
from phyplan_agents.eval.contexts import CONTEXT_SEED, SPLITS
from phyplan_agents.eval.executors import EXECUTORS, RayExecutor, make_executor, usable_cores
from phyplan_agents.eval.harness import DEFAULT_TRIALS, SweepError, UnitSpec, run_sweep
from phyplan_agents.eval.registry import AgentSpec, agent_names

#: The paper's task order (Table 1).
TASK_ORDER = ("Bounce", "Launch", "Slide", "Bridge", "Ricochet")
#: The setting both CLIs default to, the paper's; the leaderboard's default (quick) preset runs it too,
#: so that ``phyplan-eval``'s results are in the folder the default leaderboard reads.
DEFAULT_SETTING = "realistic"
#: Describes, for ``--help``, each preset's value of one of its fields (the leaderboard's presets).
PresetDefaults = Callable[[str], str]


#: The ``--task`` word for every held-out task (``phyplan_envs.HELD_OUT_TASKS``), for the frozen rerun.
HELD_OUT = "held-out"


def parse_tasks(names: Sequence[str]) -> list[str]:
    """Task names from the command line, in any case or as env ids (``phyplan/Launch-v0``).

    ``all`` means every registered task but the held-out ones (``phyplan_envs.TASK_NAMES``): the
    paper's in its order, then the others' by name; ``held-out`` means the held-out tasks, which
    otherwise run only when named.
    """
    groups = {"all": [t for t in TASK_ORDER if t in phyplan_envs.TASK_NAMES] +
                     [t for t in phyplan_envs.TASK_NAMES if t not in TASK_ORDER],
              HELD_OUT: list(phyplan_envs.HELD_OUT_TASKS)}
    if all(name.lower() in groups for name in names):
        return list(dict.fromkeys(task for name in names for task in groups[name.lower()]))
    by_key = {key: task for task, env_id in phyplan_envs.ENV_ID_OF.items() for key in (task.lower(), env_id.lower())}
    broken = {task.lower(): reason for task, reason in phyplan_envs.BROKEN_TASKS.items()}
    for name in names:
        if name.lower() in broken:  # a plugin's task that did not load: say why, not "unknown"
            raise ValueError(broken[name.lower()])
    unknown = [name for name in names if name.lower() not in by_key]
    if unknown:
        raise ValueError(f"unknown task(s) {unknown}; tasks are {list(phyplan_envs.TASKS)} (any case, or "
                         f"their env ids {list(phyplan_envs.ENV_IDS)}), 'all' or '{HELD_OUT}'")
    return list(dict.fromkeys(by_key[name.lower()] for name in names))


def add_selection_arguments(parser: argparse.ArgumentParser, default_tasks: Sequence[str] | None,
                            default_help: str | None = None) -> None:
    """``--agent/--agents`` and ``--task/--tasks`` (either spelling in both CLIs).

    ``default_tasks`` None: ``--task`` is required, unless ``default_help`` says what fills it when it is
    not given (the leaderboard's preset: the option is then ``None``).
    """
    parser.add_argument("--agent", "--agents", dest="agents", nargs="+", metavar="AGENT",
                        help=f"registered agent(s) ({', '.join(agent_names())}) or module:Class")
    tasks_help = (f"task(s): {', '.join(parse_tasks(['all']))} (any case), env ids such as phyplan/Launch-v0, 'all' "
                  f"(those) or '{HELD_OUT}' (the held-out tasks {', '.join(phyplan_envs.HELD_OUT_TASKS)}, run only "
                  "when asked for)")
    if default_tasks is None:
        parser.add_argument("--task", "--tasks", dest="tasks", nargs="+", metavar="TASK",
                            required=default_help is None,
                            help=tasks_help if default_help is None else f"{tasks_help} (default: {default_help})")
    else:
        parser.add_argument("--task", "--tasks", dest="tasks", nargs="+", metavar="TASK", default=list(default_tasks),
                            help=f"{tasks_help} (default: {' '.join(default_tasks)})")


def non_negative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def fit_budget_of(spec: AgentSpec, trainer_budget: int | None) -> int:
    """The fit budget ``spec`` runs with when training agents are given ``trainer_budget`` (``--fit-budget``,
    a preset's; None: each its registered one): it applies to trainers only."""
    return spec.fit_budget if trainer_budget is None or spec.fit_budget == 0 else trainer_budget


def add_run_arguments(parser: argparse.ArgumentParser, contexts: int = 20,
                      preset_defaults: PresetDefaults | None = None) -> None:
    """The options shared by ``phyplan-eval`` and ``phyplan-leaderboard``.

    With ``preset_defaults`` (the leaderboard's), the options a preset fills default to ``None`` (then
    the leaderboard fills them from its preset) and their help shows ``preset_defaults(field)``.
    """
    def default(value: object) -> object:
        return None if preset_defaults is not None else value

    def default_help(field: str, value: object) -> str:
        """``default: ...`` for an option's help: ``value``, or each preset's value of ``field``."""
        return f"default: {value if preset_defaults is None else preset_defaults(field)}"

    parser.add_argument("--split", choices=SPLITS, default="test",
                        help="context stream: 'dev' for tuning, 'test' for reporting (default: test)")
    parser.add_argument("--setting", choices=phyplan_envs.SETTING_NAMES, default=default(DEFAULT_SETTING),
                        help="'ideal' (exact perception, execution and physics) or 'realistic' (the paper's: "
                             "camera, actuation noise, unknown physics; docs/realistic.md) "
                             f"({default_help('settings', DEFAULT_SETTING)})")
    parser.add_argument("--contexts", type=int, default=default(contexts),
                        help=f"contexts per task ({default_help('contexts', contexts)})")
    parser.add_argument("--seeds", type=int, nargs="+", default=default([0]),
                        help=f"evaluation seeds ({default_help('seeds', 0)})")
    parser.add_argument("--trials", type=int, default=DEFAULT_TRIALS,
                        help=f"real trials per context (default: {DEFAULT_TRIALS}, the paper's budget)")
    parser.add_argument("--workers", type=int, default=usable_cores(),
                        help="units run in parallel, each in a pool process with its agent single-threaded in "
                             "a process of its own; 1 runs them one by one in this process (default: the usable "
                             f"cores, {usable_cores()} here; never more than there are units)")
    parser.add_argument("--executor", choices=EXECUTORS, default="process",
                        help="'process' (a local process pool) or 'ray' (the cluster in RAY_ADDRESS, "
                             "else a private local Ray with --workers CPUs)")
    parser.add_argument("--results", default=default(str(results.DEFAULT_ROOT)),
                        help=f"results folder ({default_help('results_root', results.DEFAULT_ROOT)})")
    parser.add_argument("--force", action="store_true", help="redo units that already have results")
    parser.add_argument("--test-seed", type=non_negative_int, default=default(CONTEXT_SEED), metavar="SEED",
                        help="seed of the test split's context stream "
                             f"({default_help('test_seed', CONTEXT_SEED)}); a fresh one draws contexts "
                             "no one has looked at (docs/leaderboard.md, 'Dev and test'); the dev split's stream "
                             "never changes")
    registered_budget = "the agent's registered budget, 200 for DQN/PPO/MBPO; the paper's setting is 1000"
    parser.add_argument("--fit-budget", type=non_negative_int, default=None, metavar="N",
                        help="real trials each training agent's fit may spend "
                             f"({default_help('fit_budget', registered_budget)}); ignored by agents that "
                             "do not train")
    parser.add_argument("--trial-timeout", type=float, default=120.0,
                        help="seconds each reset/act/observe call may take (default: 120)")
    parser.add_argument("--fit-timeout", type=float, default=3600.0,
                        help="seconds building and fitting an agent may take (default: 3600)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s: {provenance.describe_versions(provenance.software_versions())}")


def units_for(args: argparse.Namespace, agents: Sequence[AgentSpec], tasks: Sequence[str],
              preset_record: dict[str, Any] | None = None) -> list[UnitSpec]:
    """Every (agent, task, seed) unit the parsed options ask for (``preset_record``: written in each result file)."""
    return [UnitSpec(agent=spec.name, entry_point=spec.entry_point, task=task, split=args.split, seed=seed,
                     contexts=args.contexts, trials=args.trials, fit_budget=fit_budget_of(spec, args.fit_budget),
                     trial_timeout_s=args.trial_timeout, fit_timeout_s=args.fit_timeout, results_root=args.results,
                     setting=args.setting, test_seed=args.test_seed, spec=spec, preset_record=preset_record)
            for spec in agents for task in tasks for seed in args.seeds]


def executor_for(args: argparse.Namespace, units: Sequence[UnitSpec]) -> Executor:
    """The executor of ``--executor`` and ``--workers`` for ``units``: no more workers than units, so a
    single unit runs in this process rather than in a pool started for it."""
    return make_executor(args.executor, min(args.workers, max(len(units), 1)))


def run_units(args: argparse.Namespace, units: list[UnitSpec], executor: Executor) -> SweepError | None:
    """Run ``units`` on ``executor``; return the units that could not run (None when all did).

    Ctrl-C ends the process with status 130 (the shell's code for it); finished units and contexts stay on disk.
    """
    if isinstance(executor, RayExecutor):
        print(f"running {len(units)} unit(s) on {executor.where}", file=sys.stderr)
    try:
        run_sweep(units, executor, force=args.force, progress=not args.no_progress)
    except SweepError as error:
        return error
    except KeyboardInterrupt:
        executor.shutdown(wait=False, cancel_futures=True)
        print("interrupted: every finished unit and context is kept; rerun the same command to resume",
              file=sys.stderr)
        raise SystemExit(130) from None
    finally:
        executor.shutdown()
    return None
