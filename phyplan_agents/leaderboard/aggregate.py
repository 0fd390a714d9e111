"""From result files to leaderboard cells: per-(agent, task) means, curves, times, and paired tests.

Everything here reads the files :mod:`phyplan_agents.eval.results` describes; nothing runs an agent.
"""
from __future__ import annotations

import dataclasses
import math
import os
import warnings
from collections.abc import Sequence

import numpy as np

from phyplan_agents.eval import provenance, results
from phyplan_agents.eval.configuration import ConfigurationMismatch
from phyplan_agents.eval.registry import AgentSpec
from phyplan_agents.leaderboard.paper import PAPER_REGRET, PAPER_TOOLS


@dataclasses.dataclass(frozen=True)
class UnitTraining:
    """What training the model of one unit (one result file) cost: wall seconds and real trials."""

    wall_s: float | None  # None: every fit loaded its model from the model cache, trained by a run not recorded here
    real_trials: int
    contexts: int  # the unit's contexts, every one of which the model served

    @property
    def share_s(self) -> float | None:
        """Each context's share of the training time."""
        return None if self.wall_s is None else self.wall_s / max(self.contexts, 1)


def fit_is_recorded(fit: dict) -> bool:
    """Whether a fit records the model it used, trained on its whole budget (by this run or, if it
    loaded a cached model, by the run its record names)."""
    model = fit.get("model")
    return fit["error"] is None and isinstance(model, dict) and model.get("real_trials") == fit["budget"]


def unit_training(unit: dict) -> UnitTraining:
    """The training cost of the result file ``unit``: its fits that trained, summed (a unit whose agent
    process was restarted refits; from the model cache it reloads the model its own first fit trained).

    Training spends at least one real trial (the harness refuses a budget of 0), so a fit that ran
    none loaded its model from the cache: its milliseconds are not what training costs. An agent
    that does not train costs 0 s.
    """
    contexts = len(unit["contexts"])
    if not (unit.get("capabilities") or {}).get("trains"):
        return UnitTraining(0.0, 0, contexts)
    trained = [fit for fit in unit["fits"] if fit["error"] is None and fit["real_trials"]]
    if not trained:
        return UnitTraining(None, 0, contexts)
    return UnitTraining(float(sum(fit["wall_s"] for fit in trained)), sum(fit["real_trials"] for fit in trained),
                        contexts)


@dataclasses.dataclass
class ComputeTime:
    """What result files record of the time their runs took: CPU seconds where a file records them,
    else its wall seconds; a file that records neither is counted in ``untimed_units``."""

    cpu_s: float = 0.0
    cpu_units: int = 0
    wall_s: float = 0.0  # of the units without CPU time
    wall_units: int = 0
    untimed_units: int = 0

    def add_unit(self, unit: dict) -> None:
        cpu_s, wall_s = results.unit_cpu_s(unit), results.unit_wall_s(unit)
        if cpu_s is not None:
            self.cpu_s, self.cpu_units = self.cpu_s + cpu_s, self.cpu_units + 1
        elif wall_s is not None:
            self.wall_s, self.wall_units = self.wall_s + wall_s, self.wall_units + 1
        else:
            self.untimed_units += 1

    def __add__(self, other: ComputeTime) -> ComputeTime:
        return ComputeTime(*(getattr(self, field.name) + getattr(other, field.name)
                             for field in dataclasses.fields(self)))

    @property
    def units(self) -> int:
        return self.cpu_units + self.wall_units + self.untimed_units


@dataclasses.dataclass
class CellResult:
    """One agent on one task, over the requested contexts and seeds.

    A failed run of a context counts in every regret figure at the regret it had reached when it
    failed (1 if it played no trial), and in the success rate as no success; it is counted in
    ``failed`` and listed in ``errors``. Times and proxy calls are over the completed runs only (a
    run killed at its deadline has no time to report).

    Time to solution, as the paper counts it, is a context's reasoning plus its share of the
    per-task training: the wall time of the fit that trained the unit's model divided by the
    contexts of the unit, all of which it served (:func:`unit_training`). A unit whose every fit
    loaded its model from the model cache ran no real trials, and the run that trained the model is
    not in its file: its share is unknown (nan, ``training_cached``), never 0 s.
    """

    agent: str
    task: str
    status: str = "ok"  # or why there is nothing to show
    budget: int = 0
    runs: int = 0  # (context, seed) runs found
    failed: int = 0
    errors: list[str] = dataclasses.field(default_factory=list)
    regret_by_context: dict[int, float] = dataclasses.field(default_factory=dict)  # mean over seeds
    regret_curve: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))  # mean after each trial
    regret_curve_se: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    cumulative_reasoning_s: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    success_rate: float = math.nan
    median_reasoning_s: float = math.nan  # per trial
    median_context_reasoning_s: float = math.nan  # per context: reasoning over its whole budget
    training_share_s: float = math.nan  # per context; 0 for an agent that does not train
    training_cached: bool = False  # a unit's model came from the model cache: its training share is unknown
    training_real_trials: float = math.nan  # real trials a unit's training spent, mean over the units that trained
    proxy_calls_per_context: float = math.nan  # as the agent reported them (reset and every trial)
    fit_wall_s: float = math.nan  # mean over the fits that trained
    fit_real_trials: float = math.nan
    fits_trained: int = 0
    fits_from_cache: int = 0  # fits that loaded a cached model: no real trials, and no training time
    #: Seeds of learning units whose fit records no model trained on its whole fit budget
    #: (``fits[i].model``, :func:`fit_is_recorded`): where their model came from is not in the files.
    unrecorded_fit_seeds: list[int] = dataclasses.field(default_factory=list)
    tools: str = "?"  # "chooses" or "reference", from the declared capabilities
    fallbacks: int | None = None  # replies the agent had to replace (its diagnostics' "fallbacks"), if it reports them
    software: set[str] = dataclasses.field(default_factory=set)  # provenance.describe_versions of each file
    mujoco_versions: set[str] = dataclasses.field(default_factory=set)  # the MuJoCo each file was recorded with
    contexts_on_disk: int = 0  # the most contexts a file holds (the cell uses the first ``contexts``)
    configuration_hashes: set[str] = dataclasses.field(default_factory=set)  # of the files that built the agent
    context_seeds: dict[int, str] = dataclasses.field(default_factory=dict)  # context stream -> a file played on it
    fit_budget: int | None = None  # the fit budget the units ran with
    compute: ComputeTime = dataclasses.field(default_factory=ComputeTime)  # of the result files, whole

    @property
    def time_to_solution_s(self) -> float:
        """Median reasoning per context plus the training share per context (nan when either is unknown)."""
        return self.median_context_reasoning_s + self.training_share_s

    @property
    def has_results(self) -> bool:
        return bool(self.regret_by_context)

    @property
    def regret_mean(self) -> float:
        return float(np.mean(list(self.regret_by_context.values()))) if self.has_results else math.nan

    @property
    def regret_se(self) -> float:
        return results.standard_error(list(self.regret_by_context.values()))


def summarize_units(agent: str, task: str, units: Sequence[dict], contexts: int) -> CellResult:
    """The :class:`CellResult` of result files ``units`` (one per seed), over contexts 0..contexts-1."""
    cell = CellResult(agent, task)
    budgets = {unit["header"]["trials"] for unit in units}
    if len(budgets) != 1:
        raise ValueError(f"{agent}/{task}: seeds were run with different trial budgets {sorted(budgets)}")
    cell.budget = budget = budgets.pop()
    cell.fit_budget = max(unit["header"]["fit_budget"] for unit in units)
    regrets: dict[int, list[float]] = {}
    curves, times, reasoning, successes, proxy_calls = [], [], [], [], []
    training_shares: list[float | None] = []  # one per context used
    trainings = [unit_training(unit) for unit in units]
    for unit, training in zip(units, trainings):
        cell.compute.add_unit(unit)
        versions = unit.get("run", {}).get("software")
        if versions:
            cell.software.add(provenance.describe_versions(versions))
            if versions.get("mujoco"):
                cell.mujoco_versions.add(versions["mujoco"])
        cell.contexts_on_disk = max(cell.contexts_on_disk, len(unit["contexts"]))
        configuration = unit.get("configuration") or {}
        if configuration.get("hash"):
            cell.configuration_hashes.add(configuration["hash"])
        capabilities = unit.get("capabilities")
        if capabilities is not None:
            cell.tools = "chooses" if capabilities["chooses_tools"] else "reference"
            if capabilities.get("trains") and not any(fit_is_recorded(fit) for fit in unit["fits"]):
                cell.unrecorded_fit_seeds.append(unit["header"]["seed"])
        for context in unit["contexts"]:
            if context["index"] >= contexts:
                continue
            cell.runs += 1
            training_shares.append(training.share_s)
            fallbacks = (context.get("diagnostics") or {}).get("fallbacks")
            if isinstance(fallbacks, (int, float)):
                cell.fallbacks = (cell.fallbacks or 0) + int(fallbacks)
            curve = results.regret_curve(context, budget)
            curves.append(curve)
            regrets.setdefault(context["index"], []).append(curve[-1])
            successes.append(any(trial["success"] for trial in context["trials"]))
            if context["status"] != "ok":
                cell.failed += 1
                cell.errors.append(results.context_failure(context, unit["header"]["seed"], curve[-1]))
                continue
            thinking = results.reasoning_times(context)
            reasoning += thinking
            cumulative = np.cumsum(thinking)
            times.append(np.concatenate([cumulative, np.full(budget - len(cumulative), cumulative[-1])]))
            proxy_calls.append(context["reset_proxy_calls"] + sum(trial["proxy_calls"] for trial in context["trials"]))
    if curves:
        cell.regret_by_context = {index: float(np.mean(values)) for index, values in sorted(regrets.items())}
        curves = np.array(curves)
        cell.regret_curve = curves.mean(axis=0)
        cell.regret_curve_se = curves.std(axis=0, ddof=1) / np.sqrt(len(curves)) if len(curves) > 1 \
            else np.full(budget, np.nan)
        cell.success_rate = float(np.mean(successes))
    if times:
        cell.cumulative_reasoning_s = np.mean(times, axis=0)
        cell.median_reasoning_s = float(np.median(reasoning))
        cell.median_context_reasoning_s = float(np.median([total[-1] for total in times]))
        cell.proxy_calls_per_context = float(np.mean(proxy_calls))
    cell.training_cached = None in training_shares
    if training_shares and not cell.training_cached:
        cell.training_share_s = float(np.mean(training_shares))
    spent = [training.real_trials for training in trainings if training.wall_s is not None]
    if spent:
        cell.training_real_trials = float(np.mean(spent))
    fits = [fit for unit in units for fit in unit["fits"] if fit["error"] is None]
    trained = [fit for fit in fits if fit["real_trials"]]  # the others loaded a cached model (unit_training)
    cell.fits_trained, cell.fits_from_cache = len(trained), len(fits) - len(trained)
    if trained:
        cell.fit_wall_s = float(np.mean([fit["wall_s"] for fit in trained]))
        cell.fit_real_trials = float(np.mean([fit["real_trials"] for fit in trained]))
    return cell


@dataclasses.dataclass
class AgentRow:
    """A leaderboard row: one agent (registered, or known only from the paper) on every task."""

    name: str
    paper_name: str | None
    status: str  # "ok" or why it was not run
    cells: dict[str, CellResult]

    @property
    def tools(self) -> str:
        """From the capabilities recorded with the results, else from the paper's description."""
        recorded = {cell.tools for cell in self.cells.values()} - {"?"}
        if recorded:
            return recorded.pop()
        if self.paper_name in PAPER_REGRET:
            return PAPER_TOOLS.get(self.paper_name, "reference")
        return "?"

    def complete(self, tasks: Sequence[str]) -> bool:
        """Whether the row has results on every one of ``tasks``."""
        return all(self.cells[task].has_results for task in tasks)

    def mean_regret(self, tasks: Sequence[str]) -> tuple[float, float]:
        """The average over ``tasks`` of the per-task regret means, with its SE (independent tasks);
        nan unless the row has every task."""
        if not self.complete(tasks):
            return math.nan, math.nan
        cells = [self.cells[task] for task in tasks]
        return (float(np.mean([cell.regret_mean for cell in cells])),
                float(np.sqrt(np.sum(np.square([cell.regret_se for cell in cells]))) / len(cells)))

    def mean_reasoning_s(self, tasks: Sequence[str]) -> float:
        """Cumulative reasoning time per context after the budget, mean over ``tasks``."""
        totals = [self.cells[task].cumulative_reasoning_s for task in tasks]
        return float(np.mean([total[-1] for total in totals])) if all(len(t) for t in totals) else math.nan

    def mean_training_share_s(self, tasks: Sequence[str]) -> float:
        """Each context's share of the per-task training, mean over ``tasks`` (nan when one is unknown)."""
        return float(np.mean([self.cells[task].training_share_s for task in tasks]))

    def compute(self, tasks: Sequence[str]) -> ComputeTime:
        """The recorded time of the row's result files on ``tasks``."""
        return sum((self.cells[task].compute for task in tasks), ComputeTime())

    def mean_success(self, tasks: Sequence[str]) -> float:
        return float(np.mean([self.cells[task].success_rate for task in tasks]))


def collect(root: str | os.PathLike, split: str, agents: Sequence[AgentSpec], tasks: Sequence[str],
            seeds: Sequence[int], contexts: int, paper_only_rows: bool = True,
            unregistered: bool = False) -> list[AgentRow]:
    """Read every (agent, task, seed) result under ``root`` into leaderboard rows.

    Unavailable agents get a row that says why; with ``paper_only_rows``, the paper's agents that
    no registered agent stands for get a row with the paper's figures only; with ``unregistered``,
    every other agent that has results under ``root`` gets a row too (e.g. one run as ``module:Class``).

    Raises :class:`~phyplan_agents.eval.configuration.ConfigurationMismatch` when one agent's files
    hold different configuration hashes, and ``ValueError`` when the files were played on different
    context streams (test seeds): neither may be mixed in one table.
    """
    rows = [_row(root, split, spec.name, spec.paper_name, spec.check_available(), tasks, seeds, contexts)
            for spec in agents]
    if unregistered:
        known = {spec.name for spec in agents}
        rows += [_row(root, split, name, None, (True, ""), tasks, seeds, contexts)
                 for name in results.agents_with_results(root, split) if name not in known]
    _check_one_context_stream(rows)
    if paper_only_rows:
        represented = {spec.paper_name for spec in agents}
        for paper_name in PAPER_REGRET:
            if paper_name not in represented:
                status = "not run: no agent in this repository implements it yet"
                rows.append(AgentRow(paper_name, paper_name, status,
                                     {task: CellResult(paper_name, task, status=status) for task in tasks}))
    return rows


def _row(root: str | os.PathLike, split: str, name: str, paper_name: str | None, availability: tuple[bool, str],
         tasks: Sequence[str], seeds: Sequence[int], contexts: int) -> AgentRow:
    available, reason = availability
    status = "ok" if available else f"not run: {reason}"
    cells = {}
    hashes: dict[str, str] = {}  # configuration hash -> a file holding it
    for task in tasks:
        files = [results.unit_path(root, split, name, task, seed) for seed in seeds]
        found = {file: results.read_json(file) for file in files if file.exists()}
        for file, unit in found.items():
            hashes.setdefault((unit.get("configuration") or {}).get("hash"), str(file))
        if not available:
            cells[task] = CellResult(name, task, status=status)
        elif not found:
            cells[task] = CellResult(name, task, status="no results yet")  # no path: the README block must not depend on where it was built
        else:
            cells[task] = summarize_units(name, task, list(found.values()), contexts)
            cells[task].context_seeds = {unit["header"]["context_seed"]: str(file) for file, unit in found.items()}
    hashes.pop(None, None)  # an agent that never built (or a file from before hashes): nothing to compare
    if len(hashes) > 1:
        (first, first_file), (second, second_file) = list(hashes.items())[:2]
        raise ConfigurationMismatch(
            f"{name}: results of different configurations cannot share a table: hash {first} ({first_file}) and "
            f"hash {second} ({second_file}); rerun the stale units with --force, or tabulate each configuration "
            "from its own --results folder")
    return AgentRow(name, paper_name, status, cells)


def _check_one_context_stream(rows: Sequence[AgentRow]) -> None:
    """Refuse a table whose files were played on different context streams (their pairing would be void)."""
    streams: dict[int, str] = {}
    for row in rows:
        for cell in row.cells.values():
            for seed, file in cell.context_seeds.items():
                streams.setdefault(seed, file)
    if len(streams) > 1:
        (first, first_file), (second, second_file) = list(streams.items())[:2]
        raise ValueError(f"results of different context streams cannot share a table: context seed {first} "
                         f"({first_file}) and {second} ({second_file}); give each test seed its own --results folder")


#: The family-wise error rate the leaderboard's significance marks hold (after Holm's adjustment).
SIGNIFICANCE = 0.05


def holm_adjusted(p_values: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjustment of a family of p-values (None, an untestable comparison, stays None
    and is not counted in the family): the adjusted p of the i-th smallest of m is
    max over j <= i of min(1, (m - j + 1) p_(j)), so "adjusted p < alpha" holds the chance of any false
    positive in the family below alpha, whatever the dependence between the tests."""
    tested = sorted((p, index) for index, p in enumerate(p_values) if p is not None)
    adjusted: list[float | None] = [None] * len(p_values)
    running = 0.0
    for rank, (p, index) in enumerate(tested):
        running = max(running, min(1.0, (len(tested) - rank) * p))
        adjusted[index] = running
    return adjusted


def paired_wilcoxon(better: dict[int, float], worse: dict[int, float]) -> tuple[float | None, int]:
    """One-sided paired Wilcoxon signed-rank test of "``better``'s regret is lower than ``worse``'s"
    over the contexts both have; returns (p-value, number of pairs). The p-value is None when
    there is no pair or every pair is tied (no evidence either way)."""
    from scipy.stats import wilcoxon

    shared = sorted(set(better) & set(worse))
    differences = np.array([better[i] - worse[i] for i in shared])
    if not np.any(differences != 0):
        return None, len(shared)
    with warnings.catch_warnings():  # scipy warns on ties, which the test handles
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(wilcoxon(differences, alternative="less").pvalue), len(shared)
