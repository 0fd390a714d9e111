"""Soft-adaptive MCTS over a construction's controls (paper Algorithm 1, docs/algorithms.md section 4).

:func:`search_controls` runs several searches at once (one per construction: the GFlowNet's reward
of a batch of constructions, PhyPlan's top-k candidates) against one batched objective, so that a
proxy call serves every search. The controls of a search are its construction's used controls,
normalised to the unit cube; the caller maps them to physical units and adds the GP-UCB correction.

Two tree shapes (:class:`MCTSConfig`):

* ``"per_dimension"`` (the paper's Algorithm 1): control dimensions are decided in order; for
  dimension m the D + 1 grid values are the arms of K UCB iterations, with the earlier dimensions
  fixed at their decided values and the later ones drawn uniformly (a "random completion"); then
  dimension m is fixed. The random completions of all K picks are drawn and evaluated before the
  iterations in a single objective call (the j-th pick of an arm always gets its own independent
  completion, so this changes nothing in distribution, and turns K sequential calls into one).
* ``"single"`` (the authors' code): one tree of depth H; each iteration descends by UCB to an
  unexpanded node and scores all its children by one random completion each (one call for every
  search); the greedy path (highest value at each level) gives an action per iteration, the search
  stops early when the greedy path's value changes by less than ``early_stop`` and returns the best
  of those actions.

Values are backed up by softmax weighting, ``V = sum_j e^{r_j} r_j / sum_j e^{r_j}`` (the paper's
soft MCTS), or by the plain mean (conventional MCTS, the Fig. 12 ablation).

The defaults are Algorithm 1 as written (:meth:`MCTSConfig.paper`). Our departures from it, all
off in the paper's and the authors' presets: ``completions`` > 1 (several random completions per
UCB pick), ``decide_by="value"`` (fix a dimension at its arm of highest value, not of highest UCB),
``keep_best`` (return the best evaluated action when it beats the decided one), ``refinements``
(search again on a finer grid around the decision) and ``around`` (search a box around a previous
plan instead of the whole range). ``docs/phyplan.md`` says why and what each is worth.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np

from phyplan_agents.common.checks import check_choices, check_numbers

#: ``objective(owner, unit) -> rewards (N,)``: ``owner`` (N,) is the search each row belongs to and
#: ``unit`` (N, width) its controls in [0, 1] (a search's first ``dims[owner]`` columns; the others
#: are padding to ignore). One call of it is one batched proxy call.
BatchObjective = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclasses.dataclass(frozen=True)
class MCTSConfig:
    """Parameters of :func:`search_controls`; the defaults are Algorithm 1 as written (the paper's).

    :param divisions: D: each control takes D + 1 values, a uniform grid including both bounds.
    :param iterations: K: UCB iterations per control dimension (``"single"`` tree: of the whole tree).
    :param exploration: c, the weight of the UCB bonus ``c sqrt(log N / (n + epsilon))``.
    :param epsilon: added to the visit counts of the bonus; small, so every arm is tried once first.
        0 (the authors' code) needs every child scored before it is compared, as their expansion does.
    :param backup: ``"softmax"`` (the paper) or ``"mean"`` (conventional MCTS).
    :param completions: random completions of the later dimensions evaluated per UCB pick (all its
        rewards join the arm's set); 1 is Algorithm 1 to the letter (the default), more costs
        candidates, not calls.
    :param tree: ``"per_dimension"`` (Algorithm 1) or ``"single"`` (the authors' code).
    :param decide_by: how a dimension is fixed after its K iterations (``"per_dimension"``):
        ``"ucb"``, Algorithm 1's line 19 read literally (the default; with K close to D + 1 the
        bonus then favours the arms visited least), or ``"value"``, the arm of highest backed-up value.
    :param early_stop: ``"single"`` tree: stop when the greedy path's value changes by less than this.
    :param keep_best: return the best action the search evaluated when its reward beats the value
        of the decided controls (v*). Off in the paper; with uniform random completions, coupled
        controls (a bridge's angle and yaw along the puck's path) are rarely decided right, but are
        often evaluated right once. (The single tree always returns its best greedy-path action.)
    :param refinements: after the search, search again this many times on the box of +- one grid
        step around the decided controls (a grid D / 2 times finer each time). The paper has none
        (0); its grid alone places a control no closer than half a step (4.5 degrees of yaw at D = 20).
    """

    divisions: int = 20
    iterations: int = 25
    exploration: float = 0.7
    epsilon: float = 1e-3
    backup: Literal["softmax", "mean"] = "softmax"
    completions: int = 1
    tree: Literal["per_dimension", "single"] = "per_dimension"
    decide_by: Literal["value", "ucb"] = "ucb"
    early_stop: float = 1e-4
    keep_best: bool = False
    refinements: int = 0

    def __post_init__(self):
        check_numbers(self, positive=("divisions", "iterations", "completions"),
                      non_negative=("refinements", "exploration", "epsilon"))
        check_choices(self, {"backup": ("softmax", "mean"), "tree": ("per_dimension", "single"),
                             "decide_by": ("value", "ucb")})

    @classmethod
    def paper(cls) -> MCTSConfig:
        """Algorithm 1 as written: D = 20, K = 25, c = 0.7, softmax backup, per-dimension trees,
        one random completion per UCB pick, each dimension fixed at its arm of highest UCB, none of
        our additions (the defaults)."""
        return cls()

    @classmethod
    def conventional(cls) -> MCTSConfig:
        """The paper's search with mean backup (the Fig. 12 ablation)."""
        return cls(backup="mean")

    @classmethod
    def authors_code(cls) -> MCTSConfig:
        """The authors' released search: one depth-H tree, c = 1, no epsilon, early stop."""
        return cls(exploration=1.0, epsilon=0.0, completions=1, tree="single")

    @property
    def grid(self) -> np.ndarray:
        """The D + 1 candidate values of a control, as fractions of its range."""
        return np.linspace(0.0, 1.0, self.divisions + 1)


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """What one search found, controls in [0, 1]^d.

    :param unit: the controls the search returns (Algorithm 1's v*; the single tree's best greedy-path action).
    :param value: the search's value of ``unit`` (its backed-up value; the reward of its evaluation).
    :param best_unit: the best single evaluation the search made.
    :param best_reward: its reward: "the best proxy reward found by the MCTS" (the GFlowNet's reward).
    :param evaluations: objective evaluations the search used.
    """

    unit: np.ndarray
    value: float
    best_unit: np.ndarray
    best_reward: float
    evaluations: int


def search_controls(dims: Sequence[int], objective: BatchObjective, config: MCTSConfig, rng: np.random.Generator,
                    around: Sequence[np.ndarray] | None = None, radius: float = 0.5) -> list[SearchResult]:
    """Run one search per entry of ``dims`` (its number of controls) against one batched objective.

    Every objective call carries the rows of all searches still running: the per-dimension trees
    make one call per control dimension (of the widest search), the single tree at most one per
    iteration.

    :param around: search s within the box of +- ``radius`` (a fraction of each control's range)
        around ``around[s]``, shifted inside [0, 1] where it crosses a bound; default: all of [0, 1].
    """
    dims = np.asarray(dims, dtype=int).reshape(-1)
    if len(dims) == 0:
        return []
    if (dims < 0).any():
        raise ValueError(f"dims must be >= 0, got {dims}")
    search = _search_per_dimension if config.tree == "per_dimension" else _search_single_tree
    width = int(dims.max())
    low, high = np.zeros((len(dims), width)), np.ones((len(dims), width))
    if around is not None:
        low, high = _box_around(_padded(around, dims, width), low, high, np.minimum(2 * radius, 1.0))
    results = search(dims, objective, config, rng, low, high)
    for _ in range(config.refinements):
        refined = np.flatnonzero(dims > 0)  # a construction without controls has nothing to refine
        if not len(refined):
            break
        # +- one grid step around each decision: the decision is one of the refined grid's values.
        low, high = _box_around(_padded([r.unit for r in results], dims, width), low, high,
                                np.minimum(2 / config.divisions, 1.0) * (high - low))
        again = search(dims[refined], _subset(objective, refined), config, rng, low[refined], high[refined])
        for s, result in zip(refined, again):
            results[s] = _merged(results[s], result)
    return results


def _padded(units: Sequence[np.ndarray], dims: np.ndarray, width: int) -> np.ndarray:
    """(S, width): search s's controls, padded with 0.5 past its ``dims[s]``."""
    return np.stack([np.pad(np.asarray(u, dtype=float), (0, width - d), constant_values=0.5) for u, d in zip(units, dims)])


def _box_around(centre: np.ndarray, low: np.ndarray, high: np.ndarray, span: np.ndarray | float
                ) -> tuple[np.ndarray, np.ndarray]:
    """The box of width ``span`` centred on ``centre``, shifted to lie within ``[low, high]``."""
    new_low = np.clip(centre - span / 2, low, high - span)
    return new_low, new_low + span


def _subset(objective: BatchObjective, searches: np.ndarray) -> BatchObjective:
    """``objective`` for the searches ``searches`` only, numbered 0.. in that order."""
    return lambda owner, unit: objective(searches[owner], unit)


def _merged(coarse: SearchResult, refined: SearchResult) -> SearchResult:
    """The decision of higher value (the refined one unless its own random completions misled it),
    the best evaluation of both and their evaluations."""
    decision = coarse if coarse.value > refined.value else refined
    best = coarse if coarse.best_reward > refined.best_reward else refined
    return SearchResult(unit=decision.unit, value=decision.value, best_unit=best.best_unit, best_reward=best.best_reward,
                        evaluations=coarse.evaluations + refined.evaluations)


# --- shared pieces ------------------------------------------------------------------------------------
class _ArmValues:
    """Backed-up values of a (rows, arms) array of arms: softmax-weighted or plain mean of their rewards.

    The softmax sums are kept relative to each arm's largest reward, so that no exponential over-
    or underflows whatever the rewards' range (corrected rewards are unbounded).
    """

    def __init__(self, shape: tuple[int, int], backup: str):
        self.softmax = backup == "softmax"
        self.count = np.zeros(shape)
        self._shift = np.full(shape, -np.inf)
        self._weights = np.zeros(shape)
        self._weighted = np.zeros(shape)

    def add(self, rows: np.ndarray, arms: np.ndarray, rewards: np.ndarray) -> None:
        """Add ``rewards`` (n, b), NaN where absent, to arm ``arms[i]`` of row ``rows[i]``."""
        present = ~np.isnan(rewards)
        values = np.where(present, rewards, 0.0)
        if self.softmax:
            shift = np.maximum(self._shift[rows, arms], np.where(present, rewards, -np.inf).max(axis=1))
            rescale = np.exp(self._shift[rows, arms] - shift)  # 0 for an arm without rewards yet
            weights = np.where(present, np.exp(values - shift[:, None]), 0.0)
            self._weights[rows, arms] = self._weights[rows, arms] * rescale + weights.sum(axis=1)
            self._weighted[rows, arms] = self._weighted[rows, arms] * rescale + (weights * values).sum(axis=1)
            self._shift[rows, arms] = shift
        else:
            self._weights[rows, arms] += present.sum(axis=1)
            self._weighted[rows, arms] += values.sum(axis=1)
        self.count[rows, arms] += 1

    @property
    def value(self) -> np.ndarray:
        """V per arm; 0 for an arm without rewards (its UCB bonus decides whether it is tried)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self._weights > 0, self._weighted / self._weights, 0.0)

    def ucb(self, exploration: float, epsilon: float) -> np.ndarray:
        """``V + c sqrt(log(N + 1) / (n + epsilon))``, N the row's picks so far (+1: log 1 = 0 would
        give no bonus at the second pick); an untried arm's bonus is infinite when epsilon = 0."""
        total = self.count.sum(axis=1, keepdims=True)
        visits = self.count + epsilon
        with np.errstate(divide="ignore", invalid="ignore"):
            bonus = np.where(visits > 0, exploration * np.sqrt(np.log(total + 1.0) / visits), np.inf)
        return self.value + bonus


def _argmax_random_ties(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Per row, the index of the largest score; ties broken uniformly at random."""
    top = scores >= scores.max(axis=1, keepdims=True)
    return np.argmax(top * (1.0 + rng.random(scores.shape)), axis=1)


class _BestSeen:
    """The best single evaluation of each search."""

    def __init__(self, n_searches: int, width: int):
        self.reward = np.full(n_searches, -np.inf)
        self.unit = np.full((n_searches, width), np.nan)
        self.evaluations = np.zeros(n_searches, dtype=int)

    def update(self, searches: np.ndarray, units: np.ndarray, rewards: np.ndarray) -> None:
        """``units`` (n, b, width) and ``rewards`` (n, b) (NaN where absent) of search ``searches[i]``."""
        present = ~np.isnan(rewards)
        self.evaluations[searches] += present.sum(axis=1)
        masked = np.where(present, rewards, -np.inf)
        column = masked.argmax(axis=1)
        reward = masked[np.arange(len(searches)), column]
        better = reward > self.reward[searches]
        self.reward[searches[better]] = reward[better]
        self.unit[searches[better]] = units[np.flatnonzero(better), column[better]]


def _evaluate(objective: BatchObjective, owners: np.ndarray, units: np.ndarray) -> np.ndarray:
    rewards = np.asarray(objective(owners, units), dtype=float).reshape(-1)
    if rewards.shape != (len(owners),):
        raise ValueError(f"the objective returned {rewards.shape[0]} rewards for {len(owners)} rows")
    return rewards


# --- Algorithm 1: one tree per control dimension ----------------------------------------------------------
class _PickTable:
    """The rewards of the picks of one dimension, drawn and evaluated ahead of the UCB iterations.

    Entry ``[row, arm, j, b]`` is completion b of the j-th pick of ``arm``: the decided prefix, the
    arm's grid value in column m, uniform values within the search's box after it. Rows whose dimension m is their last have
    nothing to complete and get one completion (the others are NaN).
    """

    def __init__(self, searches: np.ndarray, prefix: np.ndarray, dimension: int, last: np.ndarray,
                 arm_values: np.ndarray, low: np.ndarray, high: np.ndarray, completions: int,
                 rng: np.random.Generator):
        self.searches, self.prefix, self.dimension, self.rng = searches, prefix, dimension, rng
        self.arm_values, self.low, self.high = arm_values, low, high  # (n, arms), (n, width), (n, width)
        self.completions = np.where(last, 1, completions)
        shape = (len(searches), arm_values.shape[1], 0, completions)
        self.rewards = np.full(shape, np.nan)
        self.units = np.full((*shape, low.shape[1]), np.nan)

    @property
    def depth(self) -> int:
        return self.rewards.shape[2]

    def draw(self, objective: BatchObjective, rows: np.ndarray, arms: np.ndarray, picks: int) -> None:
        """Evaluate ``picks`` more picks of arm ``arms[i]`` of row ``rows[i]``, in one objective call."""
        start = self.depth
        grow = [(0, 0), (0, 0), (0, picks), (0, 0)]
        self.rewards = np.pad(self.rewards, grow, constant_values=np.nan)
        self.units = np.pad(self.units, grow + [(0, 0)], constant_values=np.nan)
        n, completions, width = len(rows), self.rewards.shape[3], self.units.shape[4]
        low, high = self.low[rows, None, None, :], self.high[rows, None, None, :]
        units = low + self.rng.random((n, picks, completions, width)) * (high - low)
        units[..., :self.dimension] = self.prefix[rows, None, None, :self.dimension]
        units[..., self.dimension] = self.arm_values[rows, arms][:, None, None]
        present = np.arange(completions)[None, None, :] < self.completions[rows, None, None]
        present = np.broadcast_to(present, (n, picks, completions))
        owners = np.broadcast_to(self.searches[rows, None, None], present.shape)[present]
        rewards = np.full(present.shape, np.nan)
        rewards[present] = _evaluate(objective, owners, units[present])
        self.rewards[rows, arms, start:] = rewards
        self.units[rows, arms, start:] = np.where(present[..., None], units, np.nan)


def _search_per_dimension(dims: np.ndarray, objective: BatchObjective, config: MCTSConfig, rng: np.random.Generator,
                          low: np.ndarray, high: np.ndarray) -> list[SearchResult]:
    """Algorithm 1 for every search at once, search s within the box ``[low[s], high[s]]``."""
    n_searches, width = len(dims), int(dims.max())
    grid = config.grid
    decided = np.full((n_searches, width), np.nan)
    value = np.full(n_searches, np.nan)
    best = _BestSeen(n_searches, width)
    # A construction without controls: its one possible action, evaluated once.
    fixed = np.flatnonzero(dims == 0)
    if len(fixed):
        rewards = _evaluate(objective, fixed, np.full((len(fixed), width), 0.5))
        best.update(fixed, np.full((len(fixed), 1, width), 0.5), rewards[:, None])
        value[fixed] = rewards
    # Each arm is tried once before any is tried twice (epsilon is small), so K iterations pick no
    # arm more than K - (D + 1) + 1 times: draw that many picks per arm, more only if needed.
    depth = max(1, config.iterations - len(grid) + 1)
    for dimension in range(width):
        searches = np.flatnonzero(dims > dimension)
        rows = np.arange(len(searches))
        box_low, box_high = low[searches], high[searches]
        arm_values = box_low[:, dimension, None] + grid[None, :] * (box_high - box_low)[:, dimension, None]
        table = _PickTable(searches, decided[searches], dimension, dims[searches] == dimension + 1, arm_values,
                           box_low, box_high, config.completions, rng)
        table.draw(objective, np.repeat(rows, len(grid)), np.tile(np.arange(len(grid)), len(rows)), depth)
        arms = _ArmValues((len(searches), len(grid)), config.backup)
        for _ in range(config.iterations):
            pick = _argmax_random_ties(arms.ucb(config.exploration, config.epsilon), rng)
            nth = arms.count[rows, pick].astype(int)
            short = nth >= table.depth
            if short.any():
                table.draw(objective, rows[short], pick[short], depth)
            rewards = table.rewards[rows, pick, nth]
            arms.add(rows, pick, rewards)
            best.update(searches, table.units[rows, pick, nth], rewards)
        scores = arms.ucb(config.exploration, config.epsilon) if config.decide_by == "ucb" \
            else np.where(arms.count > 0, arms.value, -np.inf)
        choice = _argmax_random_ties(scores, rng)
        decided[searches, dimension] = arm_values[rows, choice]
        finished = dims[searches] == dimension + 1
        value[searches[finished]] = np.where(arms.count[rows, choice] > 0, arms.value[rows, choice], np.nan)[finished]
    if config.keep_best:
        better = best.reward > value
        decided[better], value[better] = best.unit[better], best.reward[better]
    return [SearchResult(unit=decided[s, :dims[s]].copy(), value=float(value[s]), best_unit=best.unit[s, :dims[s]].copy(),
                         best_reward=float(best.reward[s]), evaluations=int(best.evaluations[s]))
            for s in range(n_searches)]


# --- the authors' code: one tree over all dimensions --------------------------------------------------------
class _Node:
    """A node of the single tree: ``prefix`` decided controls; its children's edges once expanded."""

    def __init__(self, prefix: np.ndarray):
        self.prefix = prefix
        self.edges: _ArmValues | None = None  # one row: the children
        self.children: dict[int, _Node] = {}
        self.sample_units: np.ndarray | None = None  # the completion each child was scored with
        self.sample_rewards: np.ndarray | None = None

    def child(self, arm: int) -> _Node:
        if arm not in self.children:
            self.children[arm] = _Node(self.sample_units[arm, :len(self.prefix) + 1])
        return self.children[arm]


class _SingleTree:
    """One search of the ``"single"`` tree: select, expand (score every child), back up, read the greedy path."""

    def __init__(self, dims: int, low: np.ndarray, high: np.ndarray, config: MCTSConfig, rng: np.random.Generator):
        self.dims, self.low, self.high, self.config, self.rng = dims, low, high, config, rng
        self.root = _Node(np.zeros(0))
        self.greedy: list[tuple[np.ndarray, float]] = []  # (action, reward) of each iteration's greedy path
        self._greedy_value: float | None = None
        self.done = False
        self._path: list[tuple[_Node, int]] = []
        self._expanding: _Node | None = None

    def propose(self) -> np.ndarray:
        """The candidates of this iteration: the children of the node to expand, or a re-evaluation."""
        node, self._path = self.root, []
        while node.edges is not None:
            arm = int(_argmax_random_ties(node.edges.ucb(self.config.exploration, self.config.epsilon), self.rng)[0])
            self._path.append((node, arm))
            if len(node.prefix) + 1 == self.dims:  # a complete action: nothing to expand, evaluate it again
                self._expanding = None
                return node.sample_units[arm:arm + 1]
            node = node.child(arm)
        self._expanding = node
        depth, grid = len(node.prefix), self.config.grid
        units = self.low + self.rng.random((len(grid), len(self.low))) * (self.high - self.low)
        units[:, :depth] = node.prefix
        units[:, depth] = self.low[depth] + grid * (self.high[depth] - self.low[depth])
        return units

    def update(self, units: np.ndarray, rewards: np.ndarray) -> None:
        """Back up this iteration's rewards and read the greedy path; stop once its value settles."""
        node = self._expanding
        if node is not None:
            node.edges = _ArmValues((1, len(rewards)), self.config.backup)
            node.edges.add(np.zeros(len(rewards), dtype=int), np.arange(len(rewards)), rewards[:, None])
            node.sample_units, node.sample_rewards = units, rewards
        for ancestor, arm in self._path:
            ancestor.edges.add(np.zeros(1, dtype=int), np.array([arm]), rewards[None, :])
        action, reward, value = self._greedy_path()
        self.greedy.append((action, reward))
        if self._greedy_value is not None and abs(value - self._greedy_value) < self.config.early_stop:
            self.done = True
        self._greedy_value = value

    def _greedy_path(self) -> tuple[np.ndarray, float, float]:
        node = self.root
        while True:
            values = node.edges.value[0]
            arm = int(np.argmax(values))
            child = node.children.get(arm)
            if child is None or child.edges is None:
                return node.sample_units[arm], float(node.sample_rewards[arm]), float(values[arm])
            node = child


def _search_single_tree(dims: np.ndarray, objective: BatchObjective, config: MCTSConfig, rng: np.random.Generator,
                        low: np.ndarray, high: np.ndarray) -> list[SearchResult]:
    """The authors' search for every search at once, search s within the box ``[low[s], high[s]]``."""
    width = int(dims.max())
    trees = [_SingleTree(int(d), low[s], high[s], config, rng) for s, d in enumerate(dims)]
    best = _BestSeen(len(dims), width)
    fixed = np.flatnonzero(dims == 0)
    if len(fixed):  # no controls: the construction's one action, evaluated once
        units = np.full((len(fixed), width), 0.5)
        rewards = _evaluate(objective, fixed, units)
        best.update(fixed, units[:, None], rewards[:, None])
        for s, reward in zip(fixed, rewards):
            trees[s].greedy.append((units[0], float(reward)))
            trees[s].done = True
    for _ in range(config.iterations):
        running = [s for s, tree in enumerate(trees) if not tree.done]
        if not running:
            break
        proposals = [trees[s].propose() for s in running]
        owners = np.concatenate([np.full(len(p), s) for s, p in zip(running, proposals)])
        rewards = np.split(_evaluate(objective, owners, np.concatenate(proposals)),
                           np.cumsum([len(p) for p in proposals])[:-1])
        for s, units, reward in zip(running, proposals, rewards):
            trees[s].update(units, reward)
            best.update(np.array([s]), units[None], reward[None])
    results = []
    for s, tree in enumerate(trees):
        action, reward = max(tree.greedy, key=lambda pair: pair[1])
        results.append(SearchResult(unit=action[:dims[s]].copy(), value=reward, best_unit=best.unit[s, :dims[s]].copy(),
                                    best_reward=float(best.reward[s]), evaluations=int(best.evaluations[s])))
    return results
