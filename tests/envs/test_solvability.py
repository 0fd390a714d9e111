"""Every task is solvable with its reference construction; Bridge, Ricochet and the held-out tasks need
their second tool.

The full study (20 goals per task, docs/tasks.md section 4) is marked slow: ``python -m pytest -m slow``.
The default suite checks a few goals of the quick tasks.
"""
import math

import numpy as np
import pytest

import phyplan_envs
from phyplan_envs.description import Control, FixedPlace, PolarPlace, Release, Slot, reward
from phyplan_envs.analysis.oracle import ControlSearch, nearest_reward

SOLVED = 0.9


def sampled_goals(task, n: int, seed: int = 2024) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [task.sample_goal(rng) for _ in range(n)]


def best_rewards(name: str, construction, goals, pool: int, budget: int, passes: int = 1) -> list[float]:
    """The best reward the oracle finds per goal; each pass after the first searches the goals still below
    0.9 again, from every candidate simulated so far (benchmarks/solvability_study.py ``--passes``)."""
    env = phyplan_envs.PhyPlanEnv(name)
    search = ControlSearch(env, tuple(construction), pool_size=pool, seed=0)
    best = [-np.inf] * len(goals)
    for _ in range(passes):
        best = [b if b >= SOLVED else max(b, search.best_for_goal(goal, budget=budget, target=SOLVED)[0])
                for b, goal in zip(best, goals)]
    return best


def test_nearest_reward_is_the_reward_of_the_outcome_nearest_to_the_goal():
    outcomes = np.array([[0.5, 0.0], [0.1, -0.28], [-0.3, -0.3]])
    goal, start = np.array([0.1, -0.3]), (0.0, 0.0, 0.33)
    assert nearest_reward(outcomes, goal, start) == reward(outcomes[1], goal, np.zeros(2))
    assert nearest_reward(outcomes, goal, start) == max(reward(o, goal, np.zeros(2)) for o in outcomes)


@pytest.mark.parametrize("name, point", [("Ricochet", (-0.3, -0.4)), ("Ricochet", (-0.5, 0.2)),
                                         ("Bridge", (-0.2, -0.3)), ("Bridge", (-0.375, 0.0))])
def test_placement_at_puts_the_slot_anchor_on_the_point(name, point):
    task = phyplan_envs.TASKS[name]()
    extras = {c.name: 0.5 * (c.low + c.high) for c in task.extra_controls}
    extras.update(task.placement_at(1, np.array(point)))
    anchor = task.slot_anchor(1, extras)[:2]
    if name == "Ricochet":  # (r, alpha) reach every point of the x <= 0 half-annulus
        np.testing.assert_allclose(anchor, point, atol=1e-12)
    else:  # only alpha is free: the anchor is on the slot circle, in the point's direction
        np.testing.assert_allclose(anchor / np.linalg.norm(anchor), np.array(point) / np.linalg.norm(point), atol=1e-12)
    assert task.placement_at(0, np.array(point)) == {}  # slot 1 has a fixed place


def test_slot_placements_and_releases_are_checked_data():
    """Where a surface slot stands and how the object is released are data (docs/tasks.md section 1.8)."""
    angle = Control("a", "rad", 0.0, math.pi / 2, "an angle")
    gap = PolarPlace(0.375, "a", opposite=True)
    np.testing.assert_allclose(gap.anchor({"a": 0.3}), [-0.375 * math.cos(0.3), -0.375 * math.sin(0.3), 0.0])
    # The angle is taken at its turn nearest the range, then clipped: just past either end gives that end.
    assert gap.controls_at(gap.anchor({"a": 0.3})[:2], {"a": angle}) == {"a": pytest.approx(0.3)}
    assert gap.controls_at(np.array([-1.0, 0.05]), {"a": angle}) == {"a": 0.0}
    assert gap.controls_at(np.array([0.05, -1.0]), {"a": angle}) == {"a": math.pi / 2}
    assert FixedPlace((0.1, 0.2, 0.3)).controls_at(np.zeros(2), {}) == {}
    with pytest.raises(ValueError, match="slot 's'"):
        Slot("s", "surface", "no placement")
    with pytest.raises(ValueError, match="slot 's'"):
        Slot("s", "striker", "a placement", FixedPlace((0.0, 0.0, 0.0)))
    for kind, height_control in (("drop", ""), ("strike", "height"), ("throw", "")):
        with pytest.raises(ValueError, match="a release is"):
            Release(kind, height_control)


def test_an_anchored_search_places_the_wedge_on_the_balls_path():
    env = phyplan_envs.PhyPlanEnv("Ricochet")
    search = ControlSearch(env, (12, 6), pool_size=8, seed=0)
    assert search.anchored_slots == (1,) and search.pool_anchored.sum() == 4
    assert search.trials == 8 + 4  # one probe per anchored candidate, counted
    unit = search.pool[1]
    controls = search.controls(unit, anchored=True)
    landing = search._trial((12, 0), controls, (4.5, 4.5))
    anchor = env.task.slot_anchor(1, {"slot2_radius": controls[8], "slot2_angle": controls[9]})[:2]
    assert np.linalg.norm(anchor - landing) < 0.2 * 0.8 + 0.2 * np.pi * np.linalg.norm(landing) + 1e-9


def test_a_goal_search_spends_at_most_its_budget_and_returns_what_it_simulated():
    env = phyplan_envs.PhyPlanEnv("Launch")
    search = ControlSearch(env, (12,), pool_size=16, seed=0)
    before = search.trials
    value, controls = search.best_for_goal((-0.3, -0.3), budget=30, target=2.0)  # unreachable: spends it all
    assert search.trials - before == 30
    env.reset(options={"goal": (-0.3, -0.3)})
    assert np.isclose(env.step({"tools": np.array([12]), "controls": controls})[1], value)


@pytest.mark.parametrize("name, pool, budget", [("Launch", 96, 80), ("Bounce", 96, 80), ("Ricochet", 256, 160)])
def test_reference_construction_solves_a_few_goals(name, pool, budget):
    task = phyplan_envs.TASKS[name]()
    rewards = best_rewards(name, task.reference_construction, sampled_goals(task, 3), pool=pool, budget=budget)
    assert min(rewards) >= SOLVED, rewards


@pytest.mark.slow
@pytest.mark.parametrize("name", list(phyplan_envs.TASKS))  # the held-out tasks too: no agent, the oracle
def test_reference_construction_solves_20_goals(name):
    task = phyplan_envs.TASKS[name]()
    # Ricochet's outcomes scatter by centimetres where the ball meets the wedge's edges: its search
    # needs more starts and more samples to land within the 5 % of the distance that R >= 0.9 means.
    # Causeway's pool needs candidates with both bridges on the path, their two yaws and the shared
    # gap angle all near the path's: rare among the anchored candidates (with a second slot angle, pool
    # 384 certified 9 of 20 goals). Its later passes start the goals still below 0.9 from the aligned
    # candidates the other goals' searches found (pass 1: 16 of 20 goals, pass 2: 18, pass 4: 19).
    pool, budget, passes = {"Ricochet": (1024, 480, 1), "Causeway": (2048, 240, 8)}.get(name, (384, 240, 1))
    rewards = best_rewards(name, task.reference_construction, sampled_goals(task, 20), pool=pool, budget=budget,
                           passes=passes)
    print(name, task.reference_construction, "best R per goal:", np.round(rewards, 3).tolist())
    assert min(rewards) >= SOLVED, np.round(rewards, 3)


PENDULUMS = [variant.option for variant in phyplan_envs.TOOL_CATALOG if variant.kind == phyplan_envs.ToolKind.PENDULUM]
EVERY_OPTION = range(len(phyplan_envs.TOOL_CATALOG))
#: The constructions without the tool each task is about, which must not reach R = 0.9 on any goal.
#: Bridge, Ricochet, Cascade: every option in slot 1, slot 2 empty. Causeway: each pendulum (a wedge or
#: bridge in the striker slot is held out of the puck's reach) with either gap left empty. Spillway:
#: Bridge's. (Cascade is solvable with a pendulum, not a wedge, in slot 2: its bob can bat the flying
#: ball into the box; Spillway with a wedge, not a bridge, in the gap: the falling puck can jump off its
#: incline over the ring; docs/tasks.md section 11.)
WITHOUT_THE_TOOL = {
    "Bridge": [(option, 0) for option in EVERY_OPTION],
    "Ricochet": [(option, 0) for option in EVERY_OPTION],
    "Cascade": [(option, 0) for option in EVERY_OPTION],
    "Causeway": [(pendulum, *gaps) for pendulum in PENDULUMS for gaps in ((0, 0), (13, 0), (0, 13))],
    "Spillway": [(option, 0) for option in EVERY_OPTION],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(WITHOUT_THE_TOOL))
def test_unsolvable_without_the_tool(name):
    task = phyplan_envs.TASKS[name]()
    goals = sampled_goals(task, 20)
    for construction in WITHOUT_THE_TOOL[name]:
        # Without the tool the outcome does not depend on the goal (a flat marker; a box only when the
        # object reaches it): the pool's outcomes bound every goal at once; the local search then tries
        # hard on each goal.
        rewards = best_rewards(name, construction, goals, pool=256, budget=40)
        print(name, construction, f"best R {max(rewards):.3f}", flush=True)
        assert max(rewards) < SOLVED, (construction, np.round(rewards, 3))
