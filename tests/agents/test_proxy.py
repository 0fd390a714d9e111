"""The batched proxy simulator: interface, invalid constructions, geometry, the scene it composes,
the scenes it refuses, agreement with MuJoCo."""
import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs
from phyplan_agents.phyplan.proxy import make_proxy
from phyplan_agents.phyplan.proxy.geometry import DTYPE, ConvexShape, PlacedShape, first_touch
from phyplan_agents.phyplan.proxy.surfaces import CircleTop, PolygonTop, support_tops
from phyplan_envs.description import FixedPlace, Release

TASKS = ("Launch", "Slide", "Bounce", "Bridge", "Ricochet")


@pytest.fixture(scope="module")
def envs():
    torch.set_num_threads(1)
    made = {name: gym.make(phyplan_envs.ENV_ID_OF[name], max_trials=1000) for name in TASKS}
    yield made
    for env in made.values():
        env.close()


@pytest.fixture(scope="module")
def proxies(envs):
    return {name: make_proxy(env.unwrapped.description) for name, env in envs.items()}


def _random_controls(description, n, rng):
    low = np.array([c.low for c in description.controls])
    high = np.array([c.high for c in description.controls])
    return rng.uniform(low, high, (n, len(low)))


@pytest.mark.parametrize("task", TASKS)
def test_batched_outcomes_rewards_and_counters(task, envs, proxies):
    description = envs[task].unwrapped.description
    proxy = proxies[task]
    proxy.reset_counters()
    rng = np.random.default_rng(0)
    n = 64
    tools = np.array([description.reference_construction] * n)
    controls = _random_controls(description, n, rng)
    goal = envs[task].unwrapped.task.sample_goal(rng)
    outcomes = proxy.outcomes(tools, controls, goal)
    rewards = proxy.rewards(torch.as_tensor(tools), torch.as_tensor(controls), goal)
    assert outcomes.shape == (n, 2) and rewards.shape == (n,)
    assert np.all(np.isfinite(outcomes)) and np.all(np.isfinite(rewards))
    expected = 1 - np.linalg.norm(outcomes - goal, axis=1) / np.linalg.norm(goal)
    np.testing.assert_allclose(rewards, expected, atol=1e-12)
    assert proxy.calls == 2 and proxy.evaluated == 2 * n
    # One candidate alone gets the same prediction as inside the batch.
    np.testing.assert_allclose(proxy.outcomes(tools[3:4], controls[3:4], goal), outcomes[3:4], atol=1e-9)


@pytest.mark.parametrize("task", TASKS)
def test_constructions_that_cannot_move_or_are_invalid_predict_the_start(task, envs, proxies):
    description = envs[task].unwrapped.description
    n_slots = len(description.slots)
    extra = [0] * len(description.material_choices)
    rng = np.random.default_rng(1)
    bridge = 15
    constructions = [[bridge] + [0] * (n_slots - 1) + extra]  # a bridge held above the object moves nothing
    if n_slots == 2:
        constructions.append([12, 12] + extra)  # the same pendulum twice: invalid
    if task == "Bounce":
        constructions = [[0] + extra]  # nothing under the dropped ball
    tools = np.array(constructions)
    controls = _random_controls(description, len(tools), rng)
    goal = np.array([0.3, -0.4])
    # A dropped ball lands at the start up to the throwing PINN's error (it flies no distance).
    np.testing.assert_allclose(proxies[task].outcomes(tools, controls, goal), 0.0, atol=2e-3)
    np.testing.assert_allclose(proxies[task].rewards(tools, controls, goal), 0.0, atol=5e-3)


def test_bad_shapes_are_rejected(proxies):
    proxy = proxies["Launch"]
    with pytest.raises(ValueError, match="tools"):
        proxy.outcomes(np.zeros((2, 2), dtype=int), np.zeros((2, 4)))
    with pytest.raises(ValueError, match="controls"):
        proxy.outcomes(np.zeros((2, 1), dtype=int), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        proxy.outcomes(np.zeros((1, 1), dtype=int), np.full((1, 4), np.nan))


def test_ball_drop_on_a_box_touches_at_the_right_time_and_misses_beside_an_edge():
    box = ConvexShape.box((0.1, 0.1, 0.05), (0.0, 0.0, 0.05))  # top at z = 0.1
    n = 3
    placed = PlacedShape.fixed(box, n, restitution=0.5)
    position = torch.tensor([[0.0, 0.0, 1.0], [0.115, 0.0, 1.0], [0.13, 0.0, 1.0]], dtype=DTYPE)
    velocity = torch.zeros(n, 3, dtype=DTYPE)
    time, normal = first_touch(placed, position, velocity, radius=0.02, gravity=9.81)
    assert time[0].item() == pytest.approx(math.sqrt(2 * (1.0 - 0.12) / 9.81), rel=1e-9)
    torch.testing.assert_close(normal[0], torch.tensor([0.0, 0.0, 1.0], dtype=DTYPE))
    # 15 mm beyond the edge the 20 mm ball still catches the rounded edge, later and with a tilted normal.
    assert time[1] > time[0] and 0.0 < normal[1, 0] < 1.0
    assert math.isinf(time[2].item())  # 30 mm beyond: it passes by


REFERENCE_CASES = {
    # task: (tools, controls, tolerance in m)
    "Launch": ([12], [0.0, -0.6, 1.0, 0.0], 0.03),
    "Slide": ([12, 2], [0.0, -0.7, 0.9, 0.0], 0.04),
    "Bounce": ([6], [-2.5, 0.0, 0.5, 0.0, 1.2], 0.01),  # the wedge's impact-class bounce: 2 mm off
    "Bridge": ([12, 15], [0.0, -0.8, 1.1, 0.0, 0.0, 0.0, 0.5, 0.7708, 0.7708], 0.08),
    "Ricochet": ([12, 6], [0.0, -0.4, 1.0, 0.0, math.pi / 2 + 0.4, 0.0, 0.5, 0.0, 0.55, 4.3], 0.08),
}


@pytest.mark.parametrize("task", TASKS)
def test_proxy_agrees_with_mujoco_on_a_sensible_action(task, envs, proxies):
    tools, controls, tolerance = REFERENCE_CASES[task]
    env = envs[task]
    env.reset(options={"goal": (0.3, -0.3)})
    _, _, _, _, info = env.step({"tools": np.array(tools), "controls": np.array(controls)})
    predicted = proxies[task].outcomes(np.array([tools]), np.array([controls]), (0.3, -0.3))[0]
    assert np.linalg.norm(predicted - info["outcome"]) < tolerance, (predicted, info["outcome"], info["event"])


def test_supports_come_from_the_fixtures_geometry(envs):
    """Bridge: the round table is one disc; the platform's convex pieces, one material at one height and
    side by side, are one support, whose top a puck crosses from the inner edge to the outer in one stage."""
    tops = support_tops(envs["Bridge"].unwrapped.description.fixtures)
    assert sorted(type(top).__name__ for top in tops) == ["CircleTop", "PolygonTop"]
    platform = next(top for top in tops if isinstance(top, PolygonTop))
    assert platform.normals.shape[0] == 12 and platform.height == pytest.approx(0.305)
    # From just inside the inner edge, across several pieces: the exit where a fine march first leaves the top.
    start = torch.tensor([[-0.52, -0.05], [-0.3, -0.45], [-0.45, -0.3]], dtype=DTYPE)
    heading = torch.tensor([[-0.2, -1.0], [-1.0, -0.15], [-0.6, -0.8]], dtype=DTYPE)
    heading = heading / heading.norm(dim=1, keepdim=True)
    steps = torch.arange(0.0, 2.0, 1e-4, dtype=DTYPE)
    for point, direction, exit in zip(start, heading, platform.exit(start, heading)):
        inside = platform.contains(point + steps[:, None] * direction, 0.0)
        assert float(exit) == pytest.approx(float(steps[int(torch.argmin(inside.int()))]), abs=2e-4)
    table = next(top for top in tops if isinstance(top, CircleTop))
    assert float(table.exit(torch.zeros(1, 2, dtype=DTYPE), heading[:1])[0]) == pytest.approx(0.25)


@pytest.mark.parametrize("task", ["Bounce", "Bridge", "Ricochet"])
def test_the_proxy_places_surface_slots_where_the_env_does(task, envs, proxies):
    env_task = envs[task].unwrapped.task
    description = envs[task].unwrapped.description
    controls = _random_controls(description, 20, np.random.default_rng(3))
    for index in proxies[task].surface_slots:
        expected = [env_task.slot_anchor(index, description.layout.extras(row)) for row in controls]
        np.testing.assert_allclose(proxies[task].anchor(index, torch.as_tensor(controls)).numpy(), expected, atol=1e-12)


def test_a_scene_the_chain_cannot_model_is_refused_in_one_line(envs):
    bridge, slide, launch = (envs[name].unwrapped.description for name in ("Bridge", "Slide", "Launch"))
    striker, gap = bridge.slots
    on_the_table = dataclasses.replace(bridge, slots=(striker, dataclasses.replace(
        gap, placement=FixedPlace((-0.1, -0.1, 0.315)))))
    cases = [
        (on_the_table, "a puck sliding on a wedge incline (slot slot2)"),
        (dataclasses.replace(launch, airborne=False), "a ball rolling to rest"),
        (dataclasses.replace(slide, slots=(), controls=slide.controls[4:], reference_construction=(0,)),
         "a strike with 0 striker slots"),
        (dataclasses.replace(slide, object=dataclasses.replace(slide.object, start=(0.0, 0.0, 0.6))),
         "a puck struck off no support"),
        (dataclasses.replace(launch, release=Release("drop", "slot1_pendulum_release")),
         "a pendulum striking a dropped ball (slot slot1)"),
    ]
    for description, interaction in cases:
        with pytest.raises(ValueError) as refused:
            make_proxy(description)
        message = str(refused.value)
        assert message.startswith(f"proxy: cannot model {interaction}") and "\n" not in message, message


@pytest.mark.parametrize("task", TASKS)
def test_a_start_perceived_millimetres_off_keeps_its_support(task, envs, proxies):
    """In the realistic setting the start is the camera's estimate: a few mm off in height, the object
    still starts on the support under it, and the outcomes move by no more than the start did."""
    description = envs[task].unwrapped.description
    x, y, z = description.object.start
    perceived = dataclasses.replace(description, object=dataclasses.replace(description.object,
                                                                            start=(x + 0.001, y, z + 0.004)))
    rng = np.random.default_rng(3)
    tools = np.tile(np.array(description.reference_construction), (64, 1))
    controls = _random_controls(description, 64, rng)
    exact = proxies[task].outcomes(tools, controls, (5.0, 5.0))
    moved = make_proxy(perceived).outcomes(tools, controls, (5.0, 5.0))
    assert np.median(np.linalg.norm(moved - exact, axis=1)) < 0.02


@pytest.mark.parametrize("shape", [ConvexShape.wedge_incline(0.05, 0.01, 0.04),
                                   ConvexShape.cylinder(0.03, 0.05, (0.1, 0.0, 0.05))])
def test_projection_is_torchs_dykstra_to_the_bit_and_nears_the_shape(shape):
    """geometry._project runs Dykstra's sweeps in numpy; it equals the same sweeps in torch."""
    from phyplan_agents.phyplan.proxy.geometry import _project

    # Points around the shape, as the rounded-edge search asks for (3 sweeps converge only near it).
    points = shape.centre + torch.as_tensor(np.random.default_rng(0).normal(0.0, 0.05, (40, 3)), dtype=DTYPE)
    expected, corrections = points, [torch.zeros_like(points) for _ in shape.offsets]
    for _ in range(3):
        for face, (normal, offset) in enumerate(zip(shape.normals, shape.offsets)):
            shifted = expected + corrections[face]
            expected = shifted - (shifted @ normal - offset).clamp(min=0.0)[:, None] * normal
            corrections[face] = shifted - expected
    projected = _project(shape, points)
    assert torch.equal(projected, expected)
    def outside(x):
        return (x @ shape.normals.T - shape.offsets).clamp(min=0.0).amax(dim=1)

    assert float(outside(projected).max()) < 0.2 * float(outside(points).max())


def test_only_the_wedges_bounce_with_the_impact_contact_class(envs, proxies):
    """The env steps a wedge's pairs in the impact class (phyplan_envs.scene.IMPACT_TOOLS): its shapes,
    and no other, tell the collision skill to use that class's tables."""
    from phyplan_agents.phyplan.proxy.shapes import bridge_deck_shape, fixture_obstacles, wedge_shapes
    n, zeros = 2, torch.zeros(2, dtype=DTYPE)
    geometry = {"plate_side": 0.2, "plate_thickness": 0.01, "incline_half_span": 0.1, "deck_thickness": 0.01,
                "deck_length": 0.3, "deck_width": 0.1, "deck_top": 0.05}
    present, position = torch.ones(n, dtype=torch.bool), torch.zeros(n, 3, dtype=DTYPE)
    assert all(s.impact for s in wedge_shapes(geometry, position, zeros, present, zeros))
    assert all(s.subset(torch.tensor([1])).impact for s in wedge_shapes(geometry, position, zeros, present, zeros))
    assert not bridge_deck_shape(geometry, position, zeros, present, zeros).impact
    fixtures = envs["Bounce"].unwrapped.description.fixtures
    assert not any(s.impact for s in fixture_obstacles(fixtures, n, 0.5))
