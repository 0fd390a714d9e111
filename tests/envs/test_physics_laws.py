"""The physics laws of docs/tasks.md section 2 hold in the simulated tasks, for several tool variants."""
import math

import numpy as np
import pytest

import phyplan_envs
from phyplan_envs.catalog import tool_variant
from phyplan_envs.description import TOOL_GEOMETRY

G = 9.81
FAR_GOAL = (4.5, 4.5)


def angle_degrees(a, b) -> float:
    cosine = np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(np.clip(cosine, -1.0, 1.0)))


def trial(env, tools, controls):
    env.reset(options={"goal": FAR_GOAL})
    return env.step({"tools": np.array(tools), "controls": np.array(controls, dtype=float)})[4]


@pytest.fixture(scope="module")
def launch():
    return phyplan_envs.PhyPlanEnv("Launch")


@pytest.mark.parametrize("option", [7, 11, 12])  # the heavy bobs: a single impact
@pytest.mark.parametrize("release", [0.6, 1.0, 1.45])
def test_launch_range_matches_impact_and_projectile_law(launch, option, release):
    variant = tool_variant(option)
    plane = -0.5
    e = 0.5 * (variant.material.restitution + 0.5)
    bob_speed = math.sqrt(2 * G * 0.30 * (1 - math.cos(release)))
    ball_speed = (1 + e) * variant.bob_mass / (variant.bob_mass + 1.0) * bob_speed
    direction = np.array([math.sin(plane), -math.cos(plane)])
    # The ball slides (frictionless) to the pillar's edge before its parabola from z = 0.33 starts.
    to_edge = 0.025 / np.abs(direction).max()
    expected_range = to_edge + ball_speed * math.sqrt(2 * (0.33 - 0.02) / G)
    info = trial(launch, [option], [0.0, plane, release, 0.0])
    outcome = info["outcome"]
    assert info["event"] == "floor"
    assert np.linalg.norm(outcome) == pytest.approx(expected_range, rel=0.10)
    assert angle_degrees(outcome, direction) < 2.0


@pytest.fixture(scope="module")
def slide():
    return phyplan_envs.PhyPlanEnv("Slide")


@pytest.mark.parametrize("friction_index", [0, 3, 5])
@pytest.mark.parametrize("release", [0.5, 1.2])
def test_slide_distance_matches_friction_law(slide, friction_index, release):
    info = trial(slide, [12, friction_index], [0.0, -0.7, release, 0.0])
    assert info["event"] == "rest"
    path = info["trajectory"]
    planar_speed = np.linalg.norm(np.diff(path.position[:, :2], axis=0), axis=1) / np.diff(path.time)
    hit = int(np.argmax(planar_speed))
    speed = planar_speed[hit]  # just after the strike (10 ms average: a slight underestimate)
    mu = 0.5 * (0.4 + phyplan_envs.catalog.SLIDE_TABLE_FRICTIONS[friction_index])
    travelled = np.linalg.norm(info["outcome"] - path.position[hit, :2])
    assert travelled == pytest.approx(speed ** 2 / (2 * mu * G), rel=0.10)
    # It slid: it is still upright on the table.
    quat = slide._simulator.data.qpos[slide._scene.object_qpos + 3:slide._scene.object_qpos + 7]
    tilt = math.degrees(2 * math.acos(min(1.0, math.sqrt(quat[0] ** 2 + quat[3] ** 2))))
    assert tilt < 5.0


@pytest.fixture(scope="module")
def bounce():
    return phyplan_envs.PhyPlanEnv("Bounce")


def first_contact_height(radius: float) -> float:
    """Ball centre height when it first touches a wedge's incline above the wedge's centre."""
    wedge = TOOL_GEOMETRY["wedge"]
    angle = wedge["incline_angle"]
    return wedge["plate_thickness"] + wedge["incline_half_span"] * math.tan(angle) + radius / math.cos(angle)


@pytest.mark.parametrize("option", [2, 4, 6])
@pytest.mark.parametrize("height", [0.4, 1.6, 3.4])  # the drop-height range's ends and middle
@pytest.mark.parametrize("yaw", [-2.5, 0.4])
def test_bounce_exit_direction_and_distance(bounce, option, height, yaw):
    info = trial(bounce, [option], [yaw, -0.5, 1.0, 0.0, height])
    assert info["event"] == "floor"
    outcome = info["outcome"]
    direction = np.array([math.sin(yaw), -math.cos(yaw)])
    assert angle_degrees(outcome, direction) < 3.0
    # Rigid frictionless 45-degree bounce where the ball first touches the incline, then free fall
    # until the ball touches the floor.
    radius = bounce.task.object.radius
    e = 0.5 * (tool_variant(option).material.restitution + bounce.task.object.material.restitution)
    impact_z = first_contact_height(radius)
    v = math.sqrt(2 * G * (height - impact_z))
    horizontal, down = (1 + e) / 2 * v, (1 - e) / 2 * v
    t = (-down + math.sqrt(down ** 2 + 2 * G * (impact_z - radius))) / G
    assert np.linalg.norm(outcome) == pytest.approx(horizontal * t, rel=0.05)


@pytest.mark.parametrize("name", ["Bridge", "Spillway"])  # Spillway: Bridge's gap and steps before a narrow ring
def test_bridge_gap_cannot_be_jumped(name):
    from phyplan_envs.tasks.bridge import GAP_OUTER_RADIUS, PLATFORM_TOP
    env = phyplan_envs.PhyPlanEnv(name)
    for plane in np.linspace(-math.pi / 2, 0.0, 5):
        # The strongest strike of the catalog (10 kg bob from horizontal), no bridge.
        info = trial(env, [12, 0], [0.0, plane, math.pi / 2, 0.0, 0.0, -0.5, 1.0, 0.0, 0.5])
        assert info["event"] == "floor", plane
        position = info["trajectory"].position
        radius = np.linalg.norm(position[:, :2], axis=1)
        on_platform = (radius > GAP_OUTER_RADIUS) & (position[:, 0] < 0) & (position[:, 1] < 0) \
            & (position[:, 2] > PLATFORM_TOP)
        assert not on_platform.any(), plane


def test_ricochet_goals_cover_the_far_half_plane_but_the_pendulum_strip():
    # docs/tasks.md: a ~ U(-pi, -pi/20), pi/20 clear of the -y axis (where a pendulum alone would do).
    task = phyplan_envs.TASKS["Ricochet"]()
    rng = np.random.default_rng(0)
    goals = np.array([task.sample_goal(rng) for _ in range(2000)])
    distance = np.linalg.norm(goals, axis=1)
    from_minus_y = np.arctan2(goals[:, 0], -goals[:, 1])
    assert (distance >= 0.3).all() and (distance <= 0.6).all()
    assert (from_minus_y >= math.pi / 20).all() and (from_minus_y <= math.pi).all()
    assert from_minus_y.min() < math.pi / 20 + 0.01 and from_minus_y.max() > math.pi - 0.01
    assert (goals[:, 1] > 0).mean() > 0.4  # behind the pillar as often as the uniform angle says (~47 %)


def test_ricochet_ball_is_elastic_and_the_other_balls_are_not():
    assert phyplan_envs.TASKS["Ricochet"].object.material.restitution == 1.0
    assert phyplan_envs.TASKS["Launch"].object.material.restitution == 0.5


def test_ricochet_pendulum_alone_stays_in_the_far_half_plane():
    env = phyplan_envs.PhyPlanEnv("Ricochet")
    for plane in np.linspace(-math.pi / 2, 0.0, 5):
        info = trial(env, [12, 0], [0.0, plane, 1.4, 0.0, 0.0, -0.5, 1.0, 0.0, 0.5, math.pi])
        assert info["outcome"][0] <= 0.03, plane


# --- the held-out tasks (docs/tasks.md section 11) -----------------------------------------------
@pytest.fixture(scope="module")
def cascade():
    return phyplan_envs.PhyPlanEnv("Cascade")


def cascade_controls(first_yaw, second_yaw, height, radius, along) -> list[float]:
    """Cascade's controls: wedge yaws in slots 1 and 2, the drop height, slot 2 at ``radius`` along ``along``."""
    alpha = math.atan2(along[1], along[0]) % (2 * math.pi)
    return [first_yaw, -0.5, 1.0, 0.0, second_yaw, -0.5, 1.0, 0.0, height, radius, alpha]


@pytest.mark.parametrize("option", [1, 3, 6])
def test_cascade_one_wedge_cannot_reach_the_goals(cascade, option):
    from phyplan_envs.tasks.cascade import DROP_HEIGHT, GOAL_DISTANCES
    # The highest drop, the fastest exit: with slot 2 empty the ball still lands short of every goal.
    info = trial(cascade, [option, 0], cascade_controls(-0.7, 0.0, DROP_HEIGHT.high, 0.5, (-1.0, -1.0)))
    assert info["event"] == "floor"
    assert np.linalg.norm(info["outcome"]) < GOAL_DISTANCES[0] - 0.15


@pytest.mark.parametrize("option", [7, 11, 12])
def test_cascade_drop_misses_a_pendulum_under_it(cascade, option):
    from phyplan_envs.tasks.cascade import DROP_HEIGHT
    # The drop-height range puts the ball's arrival between the bob's first and second passages through
    # the bottom of its arc, for every release angle: the ball falls straight to the floor.
    for release in (math.pi / 12, math.pi / 4, math.pi / 2):
        for height in (DROP_HEIGHT.low, 0.5 * (DROP_HEIGHT.low + DROP_HEIGHT.high), DROP_HEIGHT.high):
            controls = cascade_controls(0.0, 0.0, height, 0.5, (-1.0, -1.0))
            controls[1:3] = [-0.5, release]
            info = trial(cascade, [option, 0], controls)
            assert info["event"] == "floor" and np.linalg.norm(info["outcome"]) < 1e-3, (release, height)


def rebounds(trajectory, jump: float = 1.0) -> list[np.ndarray]:
    """The sampling intervals at which the ball's vertical velocity jumps up, grouped by rebound."""
    velocity = np.diff(trajectory.position, axis=0) / np.diff(trajectory.time)[:, None]
    up = np.flatnonzero(np.diff(velocity[:, 2]) > jump)
    return np.split(up, np.flatnonzero(np.diff(up) > 1) + 1) if len(up) else []


@pytest.mark.parametrize("option", [1, 3])
@pytest.mark.parametrize("height", [1.8, 2.7])
def test_cascade_second_wedge_turns_the_flight_upward(cascade, option, height):
    first_yaw = -0.7
    along = np.array([math.sin(first_yaw), -math.cos(first_yaw)])
    # Slot 2 on the path, its incline rising along it (yaw + pi): the ball climbs it and is thrown up.
    info = trial(cascade, [6, option], cascade_controls(first_yaw, first_yaw + math.pi, height, 0.35, along))
    assert info["event"] == "floor" and angle_degrees(info["outcome"], along) < 2.0
    path = info["trajectory"]
    velocity = np.diff(path.position, axis=0) / np.diff(path.time)[:, None]
    step = float(np.diff(path.time)[0])
    first, second = rebounds(path)[:2]
    before = velocity[second[0]] - [0.0, 0.0, G * step / 2]  # at the end of the last interval before the hit
    after = velocity[second[-1] + 2] + [0.0, 0.0, G * step / 2]  # at the start of the first one after it
    forward, up = before[:2] @ along, before[2]
    # A frictionless rebound off a 45-degree incline rising along the path, pair restitution e.
    e = 0.5 * (tool_variant(option).material.restitution + cascade.task.object.material.restitution)
    assert after[2] == pytest.approx((1 - e) / 2 * up + (1 + e) / 2 * forward, rel=0.08)
    assert after[:2] @ along == pytest.approx((1 - e) / 2 * forward + (1 + e) / 2 * up, abs=0.1)


@pytest.fixture(scope="module")
def causeway():
    return phyplan_envs.PhyPlanEnv("Causeway")


def causeway_controls(plane: float, release: float) -> list[float]:
    """Causeway's controls: the strike, both slots and both bridges on the strike's path."""
    alpha = (math.pi / 2 + plane) % math.pi  # the slots' polar angle of direction (sin psi, -cos psi)
    return [0.0, plane, release, 0.0, 0.0, -0.5, 1.0, alpha, 0.0, -0.5, 1.0, alpha, alpha]


def test_causeway_gaps_cannot_be_jumped(causeway):
    from phyplan_envs.tasks.causeway import FAR_INNER_RADIUS, PLATFORM_TOP, RING_TOP
    from phyplan_envs.tasks.bridge import GAP_OUTER_RADIUS
    for plane in np.linspace(-math.pi / 2, 0.0, 5):
        # The strongest strike of the catalog (10 kg bob from horizontal): without a bridge in gap 1 the
        # puck never reaches the ring; with one there but none in gap 2, never the far platform.
        for tools, beyond, top in (([12, 0, 0], GAP_OUTER_RADIUS, RING_TOP),
                                   ([12, 13, 0], FAR_INNER_RADIUS, PLATFORM_TOP)):
            info = trial(causeway, tools, causeway_controls(plane, math.pi / 2))
            assert info["event"] == "floor", (plane, tools)
            position = info["trajectory"].position
            landed = (np.linalg.norm(position[:, :2], axis=1) > beyond) & (position[:, 2] > top)
            assert not landed.any(), (plane, tools)


@pytest.mark.parametrize("bridges", [(13, 14), (15, 16)])
def test_causeway_slide_over_both_bridges_stays_within_the_friction_law(causeway, bridges):
    from phyplan_envs.tasks.bridge import LAUNCH_TABLE_RADIUS, LAUNCH_TABLE_TOP, PLATFORM_TOP
    from phyplan_envs.tasks.causeway import FAR_INNER_RADIUS
    plane, distances = -0.8, []
    for release in (1.1, 1.15, 1.2):
        info = trial(causeway, [12, *bridges], causeway_controls(plane, release))
        outcome = info["outcome"]
        assert info["event"] == "rest" and np.linalg.norm(outcome) > FAR_INNER_RADIUS, release
        assert angle_degrees(outcome, (math.sin(plane), -math.cos(plane))) < 2.0
        # From its speed just after the strike (10 ms average: a slight underestimate), Coulomb friction
        # on the rest of the table, then 0.25 m each of deck, ring and deck, then on the platform, spends
        # v^2 / 2 plus the two 5 mm steps down. The puck hops where it drops onto a deck, which only
        # loses more: the law bounds the distance from above (the hops cost under 15 % of it).
        path = info["trajectory"]
        speed = np.linalg.norm(np.diff(path.position[:, :2], axis=0), axis=1) / np.diff(path.time)
        hit = int(np.argmax(speed))
        puck = causeway.task.object.material.friction
        table, deck1, ring, deck2, platform = (0.5 * (puck + f) for f in (
            0.0, tool_variant(bridges[0]).material.friction, 0.2, tool_variant(bridges[1]).material.friction, 0.2))
        stages = (LAUNCH_TABLE_RADIUS - np.linalg.norm(path.position[hit, :2])) * table + \
            LAUNCH_TABLE_RADIUS * (deck1 + ring + deck2)
        spare = speed[hit] ** 2 / (2 * G) + (LAUNCH_TABLE_TOP - PLATFORM_TOP) - stages
        bound = FAR_INNER_RADIUS + spare / platform
        assert 0.85 * bound <= np.linalg.norm(outcome) <= 1.02 * bound, (release, bound)
        distances.append(np.linalg.norm(outcome))
    assert distances == sorted(distances)  # a stronger strike slides farther


@pytest.mark.parametrize("plane", [-0.3, -1.2])
def test_spillway_flight_off_the_ring_follows_the_projectile_law(plane):
    from phyplan_envs.tasks.bridge import PLATFORM_TOP
    from phyplan_envs.tasks.spillway import RING_OUTER_RADIUS
    env = phyplan_envs.PhyPlanEnv("Spillway")
    alpha = (math.pi / 2 + plane) % math.pi  # slot 2 and the bridge on the strike's path
    fall = math.sqrt(2 * PLATFORM_TOP / G)  # the puck's bottom from the ring's top to the floor
    distances = []
    for release in (0.9, 1.2, 1.5):
        info = trial(env, [12, 13], [0.0, plane, release, 0.0, 0.0, -0.5, 1.0, alpha, alpha])
        assert info["event"] == "floor", release
        outcome, path = info["outcome"], info["trajectory"]
        assert angle_degrees(outcome, (math.sin(plane), -math.cos(plane))) < 1.0
        # Its speed over the last 30 ms on the ring, then a parabola from the ring's edge: the puck
        # tips over the edge as it leaves, so it lands a little short (at most 3 % here).
        speed = np.linalg.norm(np.diff(path.position[:, :2], axis=0), axis=1) / np.diff(path.time)
        leaves = int(np.argmax(np.linalg.norm(path.position[:, :2], axis=1) > RING_OUTER_RADIUS))
        edge_speed = speed[leaves - 3:leaves].mean()
        assert np.linalg.norm(outcome) == pytest.approx(RING_OUTER_RADIUS + edge_speed * fall, rel=0.04), release
        distances.append(np.linalg.norm(outcome))
    assert distances == sorted(distances)  # a stronger strike lands farther
