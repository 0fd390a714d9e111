"""Search on the real simulator: certifies solvability and picks the reference constructions.

This is not an agent: it spends as many real trials as it likes. It searches the controls a
construction uses (``ControlLayout.used_by``), normalised to [0, 1]:

1. a *pool* of uniformly random control vectors, simulated once with the goal moved out of the way
   (outcomes do not depend on the goal, except through the goal box's walls), shared by all goals;
2. per goal, a multi-start local search on trials with the real goal in place: from the candidates
   simulated so far (the pool's and earlier goals') that landed nearest to the goal, trust-region
   Gauss-Newton steps that move the outcome xy onto the goal, until the reward reaches ``target``
   or the budget is spent. Outcomes are piecewise smooth in the controls (they jump where a
   contact starts or ends), which a trust region handles.

A tool in a slot that extra controls place (Ricochet's wedge, Bridge's bridge: the object must hit
it) is a needle for uniform sampling: the object flies or slides past it almost always. So such a
slot is *anchored to the path*: each candidate first runs a probe trial without that slot's tool,
and the slot is placed where the object then lands (``Task.placement_at``); the candidate's
placement controls only search an offset of +-``ANCHOR_OFFSET`` of their range around that point.
Every probe is a real trial and is counted in ``trials``. Solutions far from the unobstructed path
exist too (Ricochet: a weak strike onto a wedge beside the pillar), so half of the pool is anchored
and half uniform; a local search keeps the parameterisation of its start.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from phyplan_envs.description import reward
from phyplan_envs.env import PhyPlanEnv

FAR_GOAL = (4.5, 4.5)  # outside every scene: no goal box in the way of the pool's trials
ANCHOR_OFFSET = 0.2  # half-width of a path-anchored placement's search window, as a fraction of its range
DISTINCT_START = 0.05  # two starts of one goal's search are at least this far apart (normalised controls)


def nearest_reward(outcomes: np.ndarray, goal, start) -> float:
    """The reward for ``goal`` of the outcome (one row of ``outcomes``, (n, 2)) that landed nearest to it:
    the best that those outcomes offer."""
    goal = np.asarray(goal, dtype=float)
    nearest = outcomes[np.argmin(np.linalg.norm(outcomes - goal, axis=1))]
    return float(reward(nearest, goal, np.asarray(start, dtype=float)[:2]))


@dataclasses.dataclass
class ControlSearch:
    """Control search for one construction of one task on the real simulator.

    :param env: the (unwrapped) environment; its episode state is reset freely.
    :param construction: tool options per slot, then material choice indices.
    :param pool_size: uniformly random control vectors simulated once and shared by every goal.
    :param seed: seed of the pool and of the local search.
    """

    env: PhyPlanEnv
    construction: tuple[int, ...]
    pool_size: int = 256
    seed: int = 0

    def __post_init__(self):
        description = self.env.description
        self.construction = tuple(int(o) for o in self.construction)
        tools = self.construction[:len(description.slots)]
        self._layout = description.layout
        self.used = np.array(self._layout.used_by(tools), dtype=int)
        origin = np.zeros(2)
        self.anchored_slots = tuple(k for k, option in enumerate(tools)
                                    if option != 0 and self.env.task.placement_at(k, origin))
        self._probe_construction = tuple(0 if k in self.anchored_slots else option
                                         for k, option in enumerate(self.construction))
        self._rng = np.random.default_rng(self.seed)
        self.trials = 0
        # Every candidate simulated so far, the pool first: a goal's search starts from those that
        # landed nearest to it, whichever goal they were simulated for.
        self._archive: list[tuple[np.ndarray, bool, np.ndarray]] = []
        self.pool = self._rng.uniform(size=(self.pool_size, len(self.used)))
        self.pool_anchored = (np.arange(self.pool_size) % 2 == 1) & bool(self.anchored_slots)
        for unit, anchored in zip(self.pool, self.pool_anchored):  # their outcomes go to the archive
            self.outcome(unit, FAR_GOAL, anchored)

    def _trial(self, construction: tuple[int, ...], controls: np.ndarray, goal) -> np.ndarray:
        self.env.reset(options={"goal": goal})
        self.trials += 1
        return self.env.step({"tools": np.array(construction), "controls": controls})[4]["outcome"]

    def controls(self, unit: np.ndarray, anchored: bool = False) -> np.ndarray:
        """The full controls vector for normalised used controls ``unit`` (others mid-range).

        ``anchored`` places the anchored slots on the path, which runs a probe trial.
        """
        layout = self._layout
        unit = np.clip(unit, 0.0, 1.0)
        full = layout.fill(layout.from_unit(unit, self.used), self.used)
        if anchored:
            landing = self._trial(self._probe_construction, full, FAR_GOAL)
            for slot_index in self.anchored_slots:
                for name, value in self.env.task.placement_at(slot_index, landing).items():
                    index = layout.index(name)
                    offset = (unit[np.flatnonzero(self.used == index)[0]] - 0.5) * 2 * ANCHOR_OFFSET * \
                        (layout.high[index] - layout.low[index])
                    full[index] = np.clip(value + offset, layout.low[index], layout.high[index])
        return full

    def outcome(self, unit: np.ndarray, goal, anchored: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Outcome xy of one real trial (the goal only matters for the goal box), and its controls."""
        controls = self.controls(unit, anchored)
        outcome = self._trial(self.construction, controls, goal)
        self._archive.append((np.clip(unit, 0.0, 1.0), anchored, outcome))
        return outcome, controls

    @property
    def simulated_outcomes(self) -> np.ndarray:
        """Outcome xy (n, 2) of every candidate simulated so far, the pool's first."""
        return np.array([outcome for _, _, outcome in self._archive])

    def best_for_goal(self, goal, budget: int = 120, starts: int = 12, target: float = 1.0
                      ) -> tuple[float, np.ndarray]:
        """Best reward found for ``goal`` within ``budget`` candidates, and its controls.

        Each candidate costs one real trial (two when anchored). The ``starts`` candidates simulated
        so far (the pool's and earlier goals') that landed nearest to the goal, at least
        ``DISTINCT_START`` apart, are refined in turn (:class:`GoalSearch`) until one reaches
        ``target`` or the budget is spent.
        """
        goal = np.asarray(goal, dtype=float)
        archive = list(self._archive)
        distances = np.linalg.norm(np.array([outcome for _, _, outcome in archive]) - goal, axis=1)
        search = GoalSearch(self, goal, budget, target)
        best: Candidate | None = None
        refined: list[tuple[np.ndarray, bool]] = []
        for index in np.argsort(distances):
            if len(refined) >= starts or search.exhausted or (best is not None and best.value >= target):
                break
            unit, anchored = archive[index][0], archive[index][1]
            if any(a == anchored and np.linalg.norm(unit - u) < DISTINCT_START for u, a in refined):
                continue
            refined.append((unit, anchored))
            candidate = search.refine(search.evaluate(unit, anchored))
            if best is None or candidate.value > best.value:
                best = candidate
        return best.value, best.controls


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One simulated candidate of a goal's search."""

    unit: np.ndarray  # the normalised used controls
    anchored: bool
    outcome: np.ndarray
    controls: np.ndarray  # the full controls vector that was simulated
    value: float  # its reward for the goal


@dataclasses.dataclass
class GoalSearch:
    """The local searches for one goal, sharing a budget of ``budget`` candidates.

    :meth:`refine` runs trust-region Gauss-Newton on the outcome (a forward-difference Jacobian of
    the outcome xy, then the least-squares step that moves the outcome onto the goal, no longer
    than the trust radius: halved after a step that does not improve, doubled after one that does),
    then a (1+1) evolution strategy around its result. Gauss-Newton converges in a few steps where
    the outcome is smooth; where a small change of the controls changes which contacts happen
    (Ricochet's ball on the wedge's edge), outcomes scatter by centimetres and only sampling helps.
    """

    search: ControlSearch
    goal: np.ndarray
    budget: int
    target: float
    initial_step: float = 0.1
    final_step: float = 0.002
    difference_step: float = 0.004
    sampling_candidates: int = 40  # the evolution strategy's share of each start
    sampling_radius: float = 0.02
    spent: int = 0

    @property
    def exhausted(self) -> bool:
        return self.spent >= self.budget

    def evaluate(self, unit: np.ndarray, anchored: bool) -> Candidate:
        self.spent += 1
        outcome, controls = self.search.outcome(unit, self.goal, anchored)
        start = np.asarray(self.search.env.task.object.start)[:2]
        return Candidate(np.clip(unit, 0.0, 1.0), anchored, outcome, controls,
                         float(reward(outcome, self.goal, start)))

    def refine(self, point: Candidate) -> Candidate:
        return self.sample_around(self.gauss_newton(point))

    def gauss_newton(self, point: Candidate) -> Candidate:
        trust, n = self.initial_step, len(point.unit)
        while point.value < self.target and trust >= self.final_step and self.spent + n < self.budget:
            jacobian = np.empty((2, n))
            for i in range(n):
                step = self.difference_step if point.unit[i] + self.difference_step <= 1.0 else -self.difference_step
                probe = point.unit.copy()
                probe[i] += step
                jacobian[:, i] = (self.evaluate(probe, point.anchored).outcome - point.outcome) / step
            improved = False
            while trust >= self.final_step and not self.exhausted:
                delta = np.linalg.lstsq(jacobian, self.goal - point.outcome, rcond=None)[0]
                # Controls at a bound that the step pushes outward are held there.
                held = ((point.unit <= 0.0) & (delta < 0)) | ((point.unit >= 1.0) & (delta > 0))
                if held.any():
                    delta = np.linalg.lstsq(jacobian * ~held, self.goal - point.outcome, rcond=None)[0] * ~held
                length = np.linalg.norm(delta)
                if length > trust:
                    delta *= trust / length
                candidate = self.evaluate(point.unit + delta, point.anchored)
                if candidate.value > point.value:
                    point, improved = candidate, True
                    trust = min(2 * trust, 0.3) if length >= trust else trust
                    break
                trust *= 0.5
            if not improved:
                break
        return point

    def sample_around(self, point: Candidate) -> Candidate:
        radius, rng = self.sampling_radius, self.search._rng
        for _ in range(self.sampling_candidates):
            if point.value >= self.target or self.exhausted:
                break
            candidate = self.evaluate(point.unit + rng.normal(0.0, radius, point.unit.shape), point.anchored)
            if candidate.value > point.value:
                point, radius = candidate, min(radius * 1.5, 0.3)
            else:
                radius = max(radius * 0.9, self.final_step)
        return point
