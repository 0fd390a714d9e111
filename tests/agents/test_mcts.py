"""Soft-adaptive MCTS: finds the maximum of toy batched objectives with the expected number of calls."""
import dataclasses

import numpy as np
import pytest

from phyplan_agents.phyplan.planning import MCTSConfig, search_controls
from phyplan_agents.phyplan.planning.mcts import _ArmValues


class CountingObjective:
    """``1 - distance`` to each search's target over its first ``dims`` columns; counts calls and rows."""

    def __init__(self, targets: list[np.ndarray]):
        self.targets = targets
        self.calls, self.rows_per_call, self.searches_per_call = 0, [], []

    def __call__(self, owner: np.ndarray, unit: np.ndarray) -> np.ndarray:
        self.calls += 1
        self.rows_per_call.append(len(owner))
        self.searches_per_call.append(len(np.unique(owner)))
        rewards = np.empty(len(owner))
        for search in np.unique(owner):
            rows = owner == search
            target = self.targets[search]
            rewards[rows] = 1.0 - np.linalg.norm(unit[rows, :len(target)] - target, axis=1)
        return rewards


TARGETS = [np.array([0.3, 0.7, 0.55]), np.array([0.9, 0.1]), np.array([0.62])]
#: PhyPlan's departures from Algorithm 1 that the tests below rely on: 4 completions per pick, decided by value.
OURS = MCTSConfig(completions=4, decide_by="value")


def _search(config: MCTSConfig, seed: int = 0):
    objective = CountingObjective(TARGETS)
    results = search_controls([len(t) for t in TARGETS], objective, config, np.random.default_rng(seed))
    return objective, results


def test_per_dimension_search_finds_the_maximum_with_one_call_per_dimension():
    objective, results = _search(OURS)
    # One batched call per control dimension of the widest search, carrying every search still running.
    assert objective.calls == 3
    assert objective.searches_per_call == [3, 2, 1]
    # Each arm's K - D picks are drawn ahead: 21 arms x 5 picks x 4 completions, one completion on a last dimension.
    assert objective.rows_per_call == [21 * 5 * (4 + 4 + 1), 21 * 5 * (4 + 1), 21 * 5]
    step = 1 / 20
    for target, result in zip(TARGETS, results):
        assert result.unit.shape == target.shape
        assert np.all(np.isin(np.round(result.unit / step, 9) % 1, [0]))  # grid values only
        assert result.value == pytest.approx(1 - np.linalg.norm(result.unit - target))  # the objective there
        assert result.value > 0.85
        assert result.best_reward >= result.value - 1e-12
        # K picks per dimension, each with its completions (one on the last dimension).
        assert result.evaluations == 25 * (4 * (len(target) - 1) + 1)
    # The last dimension is decided with every earlier one fixed: its grid point nearest the target.
    assert results[2].unit[0] == pytest.approx(0.6)


def test_the_paper_preset_is_algorithm_1_as_written():
    paper = MCTSConfig.paper()
    assert paper == MCTSConfig()  # the defaults
    assert (paper.divisions, paper.iterations, paper.exploration, paper.backup, paper.tree) == \
        (20, 25, 0.7, "softmax", "per_dimension")
    assert (paper.completions, paper.decide_by, paper.keep_best, paper.refinements) == (1, "ucb", False, 0)
    objective, results = _search(paper)
    # One completion per pick: 21 arms x 5 picks drawn ahead, one row each, whatever the dimension.
    assert objective.rows_per_call == [21 * 5 * 3, 21 * 5 * 2, 21 * 5]
    assert [r.evaluations for r in results] == [25 * len(t) for t in TARGETS]


def test_the_paper_preset_fixes_a_dimension_by_ucb_not_by_value():
    # One control; reward 1 at the grid value 0.5, 0.9 elsewhere (deterministic: nothing to complete).
    # After the 21 first picks the best arm is picked once more; the bonus then sends the last three
    # picks elsewhere, and at the end an arm seen once (0.9 + 0.7 sqrt(log 26)) out-scores the best
    # arm seen twice (1 + 0.7 sqrt(log 26 / 2)): line 19 read literally does not fix the best arm.
    def peaked(owner: np.ndarray, unit: np.ndarray) -> np.ndarray:
        return np.where(np.isclose(unit[:, 0], 0.5), 1.0, 0.9)

    for seed in range(5):
        literal, = search_controls([1], peaked, MCTSConfig.paper(), np.random.default_rng(seed))
        by_value, = search_controls([1], peaked, dataclasses.replace(MCTSConfig.paper(), decide_by="value"),
                                    np.random.default_rng(seed))
        assert literal.unit[0] != pytest.approx(0.5) and literal.value == pytest.approx(0.9)
        assert literal.best_reward == 1.0  # it evaluated the best arm, and did not keep it (no keep-best)
        assert by_value.unit[0] == pytest.approx(0.5) and by_value.value == 1.0


def test_refinement_searches_a_finer_grid_around_the_decision():
    objective, results = _search(dataclasses.replace(OURS, refinements=2, keep_best=True))
    assert objective.calls == 3 * 3
    for target, result in zip(TARGETS, results):
        assert result.value > 0.97
    assert results[2].unit[0] == pytest.approx(0.62, abs=0.003)  # a 1-d search: within the finest step


def test_keep_best_returns_the_best_evaluation_when_it_beats_the_decision():
    _, decided = _search(MCTSConfig.paper(), seed=3)
    _, kept = _search(MCTSConfig(keep_best=True), seed=3)  # the same random numbers
    for plain, best in zip(decided, kept):
        assert best.value == pytest.approx(max(plain.value, plain.best_reward))


def test_mean_backup_and_the_literal_ucb_decision_still_search():
    for config in (MCTSConfig.conventional(), MCTSConfig(decide_by="ucb")):
        objective, results = _search(config)
        assert objective.calls == 3
        assert all(r.value > 0.5 for r in results)


def test_authors_code_preset_makes_at_most_one_call_per_iteration_and_stops_early():
    objective, results = _search(MCTSConfig.authors_code())
    assert objective.calls <= MCTSConfig.authors_code().iterations
    assert all(rows <= 3 * 21 for rows in objective.rows_per_call)  # at most 21 children per running search
    for target, result in zip(TARGETS, results):
        assert result.value == pytest.approx(1 - np.linalg.norm(result.unit - target))
        assert result.value > 0.8
    calls = []

    def flat(owner: np.ndarray, unit: np.ndarray) -> np.ndarray:
        calls.append(len(owner))
        return np.zeros(len(owner))

    search_controls([2], flat, MCTSConfig.authors_code(), np.random.default_rng(0))
    assert calls == [21, 21]  # root, then one child expanded; the greedy path's value did not change: stop


def test_a_construction_without_controls_is_evaluated_once():
    objective = CountingObjective([np.zeros(0), np.array([0.5])])
    results = search_controls([0, 1], objective, OURS, np.random.default_rng(0))
    assert results[0].unit.shape == (0,) and results[0].evaluations == 1 and results[0].value == 1.0
    assert results[1].unit[0] == pytest.approx(0.5)


def test_softmax_backup_is_the_softmax_weighted_mean_without_overflow():
    rewards = np.array([[0.2, 0.9, -3.0], [800.0, 799.0, np.nan]])
    values = _ArmValues((2, 1), "softmax")
    values.add(np.array([0, 1]), np.array([0, 0]), rewards[:, :2])
    values.add(np.array([0, 1]), np.array([0, 0]), rewards[:, 2:])
    for row, value in zip(rewards, values.value[:, 0]):
        row = row[~np.isnan(row)]
        weights = np.exp(row - row.max())
        assert value == pytest.approx((weights * row).sum() / weights.sum())
    means = _ArmValues((1, 1), "mean")
    means.add(np.array([0]), np.array([0]), rewards[:1])
    assert means.value[0, 0] == pytest.approx(rewards[0].mean())


def test_bad_configs_are_rejected():
    with pytest.raises(ValueError):
        MCTSConfig(backup="max")
    with pytest.raises(ValueError):
        MCTSConfig(divisions=0)
    assert dataclasses.replace(MCTSConfig.paper(), backup="mean") == MCTSConfig.conventional()
