"""Search on the real simulator: certifies solvability and picks the reference constructions.

This is not an agent: it spends as many real trials as it likes. It searches the controls a
construction uses (``TaskDescription.controls_used_by``), normalised to [0, 1]:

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

from phyplan_envs.env import PhyPlanEnv, reward

FAR_GOAL = (4.5, 4.5)  # outside every scene: no goal box in the way of the pool's trials
ANCHOR_OFFSET = 0.2  # half-width of a path-anchored placement's search window, as a fraction of its range
DISTINCT_START = 0.05  # two starts of one goal's search are at least this far apart (normalised controls)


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
        self.used = np.array(description.controls_used_by(tools), dtype=int)
        self._names = [c.name for c in description.controls]
        self._low = np.array([c.low for c in description.controls])
        self._high = np.array([c.high for c in description.controls])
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
        self.pool_outcomes = np.array([self.outcome(u, FAR_GOAL, anchored)[0]
                                       for u, anchored in zip(self.pool, self.pool_anchored)])

    def _trial(self, construction: tuple[int, ...], controls: np.ndarray, goal) -> np.ndarray:
        self.env.reset(options={"goal": goal})
        self.trials += 1
        return self.env.step({"tools": np.array(construction), "controls": controls})[4]["outcome"]

    def controls(self, unit: np.ndarray, anchored: bool = False) -> np.ndarray:
        """The full controls vector for normalised used controls ``unit`` (others mid-range).

        ``anchored`` places the anchored slots on the path, which runs a probe trial.
        """
        unit = np.clip(unit, 0.0, 1.0)
        span = self._high - self._low
        full = 0.5 * (self._low + self._high)
        full[self.used] = self._low[self.used] + unit * span[self.used]
        if anchored:
            landing = self._trial(self._probe_construction, full, FAR_GOAL)
            for slot_index in self.anchored_slots:
                for name, value in self.env.task.placement_at(slot_index, landing).items():
                    index = self._names.index(name)
                    offset = (unit[np.flatnonzero(self.used == index)[0]] - 0.5) * 2 * ANCHOR_OFFSET * span[index]
                    full[index] = np.clip(value + offset, self._low[index], self._high[index])
        return full

    def outcome(self, unit: np.ndarray, goal, anchored: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Outcome xy of one real trial (the goal only matters for the goal box), and its controls."""
        controls = self.controls(unit, anchored)
        outcome = self._trial(self.construction, controls, goal)
        self._archive.append((np.clip(unit, 0.0, 1.0), anchored, outcome))
        return outcome, controls

    def best_for_goal(self, goal, budget: int = 120, starts: int = 12, target: float = 1.0,
                      initial_step: float = 0.1, final_step: float = 0.002,
                      difference_step: float = 0.004) -> tuple[float, np.ndarray]:
        """Best reward found for ``goal`` within ``budget`` candidates, and its controls.

        Each candidate costs one real trial (two when anchored). The ``starts`` candidates simulated
        so far (the pool's and earlier goals') that landed nearest to the goal, at least
        ``DISTINCT_START`` apart, are refined in turn by trust-region Gauss-Newton on the outcome:
        a forward-difference Jacobian of the outcome xy, then the least-squares step that moves the
        outcome onto the goal, no longer than the trust radius (halved after a step that does not
        improve, doubled after one that does). A start ends when its trust radius falls below
        ``final_step``, which leaves the rest of the budget to the next start.
        """
        goal = np.asarray(goal, dtype=float)
        start_xy = np.asarray(self.env.task.object.start)[:2]
        best_value, best_controls = -np.inf, None
        spent = 0

        def evaluate(unit, anchored):
            nonlocal spent
            spent += 1
            outcome, controls = self.outcome(unit, goal, anchored)
            return outcome, controls, reward(outcome, goal, start_xy)

        archive = list(self._archive)
        distances = np.linalg.norm(np.array([outcome for _, _, outcome in archive]) - goal, axis=1)
        refined: list[tuple[np.ndarray, bool]] = []
        for index in np.argsort(distances):
            if len(refined) >= starts or spent >= budget or best_value >= target:
                break
            unit, anchored = archive[index][0].copy(), archive[index][1]
            if any(a == anchored and np.linalg.norm(unit - u) < DISTINCT_START for u, a in refined):
                continue
            refined.append((unit.copy(), anchored))
            outcome, controls, value = evaluate(unit, anchored)
            trust = initial_step
            while value < target and trust >= final_step and spent + len(unit) < budget:
                jacobian = np.empty((2, len(unit)))
                for i in range(len(unit)):
                    step = difference_step if unit[i] + difference_step <= 1.0 else -difference_step
                    probe = unit.copy()
                    probe[i] += step
                    jacobian[:, i] = (evaluate(probe, anchored)[0] - outcome) / step
                improved = False
                while trust >= final_step and spent < budget:
                    delta = np.linalg.lstsq(jacobian, goal - outcome, rcond=None)[0]
                    # Controls at a bound that the step pushes outward are held there.
                    held = ((unit <= 0.0) & (delta < 0)) | ((unit >= 1.0) & (delta > 0))
                    if held.any():
                        delta = np.linalg.lstsq(jacobian * ~held, goal - outcome, rcond=None)[0] * ~held
                    length = np.linalg.norm(delta)
                    if length > trust:
                        delta *= trust / length
                    candidate = np.clip(unit + delta, 0.0, 1.0)
                    candidate_outcome, candidate_controls, candidate_value = evaluate(candidate, anchored)
                    if candidate_value > value:
                        unit, outcome, controls, value = candidate, candidate_outcome, candidate_controls, candidate_value
                        trust = min(2 * trust, 0.3) if length >= trust else trust
                        improved = True
                        break
                    trust *= 0.5
                if not improved:
                    break
            if value > best_value:
                best_value, best_controls = value, controls
        return float(best_value), best_controls
