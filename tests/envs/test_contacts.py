"""The calibrated contacts: restitution of drops, slide distances and input checks.

Each test builds its own tiny scene with PyMJCF, ``contacts.PHYSICS_OPTIONS`` and
``contacts.pair_attributes``, independently of the calibration (``python -m phyplan_envs.calibration``).
"""
from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from phyplan_envs import contacts

BALL_RADIUS = 0.02
START_GAP = 1e-4  # the ball starts this far above the surface
RESTITUTION_TOLERANCE = 0.05
SLIDE_TOLERANCE = 0.05


def _root(name: str, impact: bool = False) -> mjcf.RootElement:
    """A model with the physics options, at the timestep of the standard or the impact class."""
    root = mjcf.RootElement(model=name)
    for key, value in contacts.PHYSICS_OPTIONS.items():
        setattr(root.option, key, value)
    root.option.timestep = (contacts.IMPACT if impact else contacts.STANDARD).timestep
    return root


def _compile(root: mjcf.RootElement) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    return model, mujoco.MjData(model)


def _drop_scene(surface: str, mass: float, restitution: float, incline_degrees: float = 0.0,
                impact: bool = False):
    """A ball and a surface whose struck face passes through the origin; returns model, data, normal."""
    root = _root("drop", impact)
    tilt = math.radians(incline_degrees)
    normal = np.array([math.sin(tilt), 0.0, math.cos(tilt)])
    if surface == "plane":
        target = root.worldbody.add("geom", name="surface", type="plane", size=[1, 1, 0.1], contype=0, conaffinity=0)
    else:
        target = root.worldbody.add("geom", name="surface", type="box", size=[0.3, 0.3, 0.05],
                                    pos=list(-0.05 * normal), euler=[0, incline_degrees, 0], contype=0, conaffinity=0)
    body = root.worldbody.add("body", name="ball", pos=[0, 0, 1])
    body.add("freejoint")
    ball = body.add("geom", name="ball", type="sphere", size=[BALL_RADIUS], mass=mass, contype=0, conaffinity=0)
    root.contact.add("pair", geom1=ball, geom2=target,
                     **contacts.pair_attributes(0.0, restitution, 0.0, restitution, impact))
    return (*_compile(root), normal)


def _bounce(model, data, normal, velocity) -> tuple[float, float]:
    """(normal restitution, tangential velocity change beyond free flight) of one impact."""
    mujoco.mj_resetData(model, data)
    data.qpos[:3] = normal * (BALL_RADIUS + START_GAP)
    data.qvel[:3] = velocity
    gravity_tangential = model.opt.gravity - (model.opt.gravity @ normal) * normal
    incoming = None
    for _ in range(4000):
        velocity_before, time_before = data.qvel[:3].copy(), data.time
        mujoco.mj_step(model, data)  # data.ncon describes the state before the step
        if data.ncon and incoming is None:
            incoming, incoming_time = velocity_before, time_before
        elif incoming is not None and not data.ncon:
            tangential_in = incoming - (incoming @ normal) * normal
            tangential_out = velocity_before - (velocity_before @ normal) * normal
            predicted = tangential_in + gravity_tangential * (time_before - incoming_time)
            return (velocity_before @ normal) / -(incoming @ normal), float(np.linalg.norm(tangential_out - predicted))
    raise AssertionError("the ball never left the surface")


@pytest.mark.parametrize("impact", [False, True])
@pytest.mark.parametrize("surface", ["plane", "box"])
@pytest.mark.parametrize("mass", [1.0, 0.0335])
@pytest.mark.parametrize("target", [0.3, 0.5, 0.75])
def test_drop_restitution_matches_target(surface, mass, target, impact):
    model, data, normal = _drop_scene(surface, mass, target, impact=impact)
    for speed in (1.0, 4.0, 8.0):
        restitution, _ = _bounce(model, data, normal, -speed * normal)
        assert abs(restitution - target) <= RESTITUTION_TOLERANCE, (speed, restitution)


@pytest.mark.parametrize("impact", [False, True])
def test_oblique_frictionless_impact_keeps_the_tangential_velocity(impact):
    model, data, normal = _drop_scene("box", 0.0335, 0.5, incline_degrees=45.0, impact=impact)
    for speed in (2.0, 6.0):
        restitution, tangential_change = _bounce(model, data, normal, np.array([0.0, 0.0, -speed]))
        assert abs(restitution - 0.5) <= RESTITUTION_TOLERANCE, (speed, restitution)
        assert tangential_change < 1e-3, (speed, tangential_change)


def test_resting_ball_sinks_less_than_a_millimetre():
    model, data, normal = _drop_scene("plane", 1.0, 0.5)
    data.qpos[2] = BALL_RADIUS
    for _ in range(round(0.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert 0.0 <= BALL_RADIUS - data.qpos[2] < 1e-3


@pytest.mark.parametrize("friction, speed", [(0.2, 1.0), (0.45, 3.0), (0.55, 4.0)])
def test_puck_slides_the_coulomb_distance_without_tipping(friction, speed):
    root = _root("slide")
    table = root.worldbody.add("geom", name="table", type="box", size=[3, 0.5, 0.05], pos=[0, 0, -0.05],
                               contype=0, conaffinity=0)
    body = root.worldbody.add("body", name="puck", pos=[-2.5, 0, 0.01])
    body.add("freejoint")
    puck = body.add("geom", name="puck", type="cylinder", size=[0.02, 0.01], mass=1.0, contype=0, conaffinity=0)
    root.contact.add("pair", geom1=puck, geom2=table, **contacts.pair_attributes(friction, 0.5, friction, 0.5))
    model, data = _compile(root)
    for _ in range(round(0.3 / model.opt.timestep)):  # settle on the table
        mujoco.mj_step(model, data)
    start = data.qpos[0]
    data.qvel[0] = speed
    max_tilt = 0.0
    for _ in range(round((1.3 * speed / (friction * 9.81) + 0.2) / model.opt.timestep)):
        mujoco.mj_step(model, data)
        max_tilt = max(max_tilt, math.acos(1.0 - 2.0 * (data.qpos[4] ** 2 + data.qpos[5] ** 2)))
    ideal = speed ** 2 / (2 * friction * 9.81)
    assert abs((data.qpos[0] - start) / ideal - 1) <= SLIDE_TOLERANCE
    assert max_tilt < math.radians(10)
    assert np.linalg.norm(data.qvel[:3]) < 0.01


def test_pair_attributes_average_the_materials():
    frictionless = contacts.pair_attributes(0.0, 0.5, 0.0, 1.0)
    assert frictionless["condim"] == 1 and "solreffriction" not in frictionless
    assert frictionless["solref"] == contacts.solref_for_restitution(0.75)
    rough = contacts.pair_attributes(0.4, 0.5, 0.2, 0.5)
    assert rough["condim"] == 3
    assert rough["friction"][:2] == pytest.approx((0.3, 0.3))
    assert rough["solref"] == contacts.solref_for_restitution(0.5)
    assert rough["solimp"] == contacts.SOLIMP
    stiffness, damping = rough["solref"]
    assert stiffness == -contacts.CONTACT_STIFFNESS and damping < 0


def test_impact_pairs_use_the_stiffer_class():
    impact = contacts.pair_attributes(0.0, 0.5, 0.0, 0.9, impact=True)
    assert impact["solref"] == contacts.IMPACT.solref_for_restitution(0.7)
    assert impact["solimp"] == contacts.IMPACT.solimp
    assert contacts.IMPACT.stiffness > contacts.STANDARD.stiffness
    assert contacts.IMPACT.timestep == pytest.approx(contacts.TIMESTEP / contacts.IMPACT.substeps)
    # The same contact made IMPACT_SPEEDUP times shorter: the skin is thinner by that factor.
    assert contacts.IMPACT.solimp[2] == pytest.approx(contacts.STANDARD.solimp[2] / contacts.IMPACT_SPEEDUP)
    assert contacts.pair_attributes(0.4, 0.5, 0.0, 0.5, impact=True)["solreffriction"][1] == -contacts.FRICTION_DAMPING


def test_impact_contact_is_shorter_and_shallower():
    durations, depths = [], []
    for impact in (False, True):
        model, data, normal = _drop_scene("plane", 0.0335, 0.5, impact=impact)
        data.qpos[:3] = normal * (BALL_RADIUS + START_GAP)
        data.qvel[:3] = -6.0 * normal
        steps, depth = 0, 0.0
        for _ in range(20000):
            mujoco.mj_step(model, data)
            if data.ncon:
                steps, depth = steps + 1, max(depth, -float(data.contact.dist[0]))
            elif steps:
                break
        durations.append(steps * model.opt.timestep)
        depths.append(depth)
    assert durations[1] == pytest.approx(durations[0] / contacts.IMPACT_SPEEDUP, rel=0.15)
    assert depths[1] == pytest.approx(depths[0] / contacts.IMPACT_SPEEDUP, rel=0.15)


@pytest.mark.parametrize("contact_class", [contacts.STANDARD, contacts.IMPACT], ids=lambda c: c.name)
def test_damping_table_interpolates_and_decreases(contact_class):
    grid, dampings = contact_class.restitution_grid, contact_class.damping_grid
    assert grid[0] <= 0.25 and grid[-1] >= 0.8
    assert all(later < earlier for earlier, later in zip(dampings, dampings[1:]))
    assert contact_class.damping_for_restitution(grid[3]) == pytest.approx(dampings[3])
    middle = 0.5 * (grid[3] + grid[4])
    assert contact_class.damping_for_restitution(middle) == pytest.approx(0.5 * (dampings[3] + dampings[4]))


def test_the_module_names_are_the_shipped_calibrations():
    calibration = contacts.CALIBRATION
    assert contacts.PHYSICS_OPTIONS is calibration.physics_options
    assert contacts.STANDARD is calibration.standard and contacts.IMPACT is calibration.impact
    assert contacts.FRICTION_DAMPING == calibration.friction_damping
    assert contacts.TIMESTEP == calibration.physics_options["timestep"] == calibration.standard.scene_timestep


def test_another_calibration_file_is_read_without_touching_the_shipped_one(tmp_path):
    """What the calibration does after rewriting the table: the imported module predates it."""
    table = json.loads(contacts.CALIBRATION_FILE.read_text())
    table["timestep"] = 2 * table["timestep"]
    table["damping"] = [2 * damping for damping in table["damping"]]
    path = tmp_path / "contact_calibration.json"
    path.write_text(json.dumps(table))
    rewritten = contacts.Calibration.from_file(path)
    assert rewritten.physics_options["timestep"] == 2 * contacts.TIMESTEP
    assert rewritten.impact.timestep == pytest.approx(2 * contacts.IMPACT.timestep)
    shipped_solref = contacts.pair_attributes(0.0, 0.5, 0.0, 0.5)["solref"]
    assert rewritten.pair_attributes(0.0, 0.5, 0.0, 0.5)["solref"][1] == pytest.approx(2 * shipped_solref[1])
    assert contacts.CALIBRATION == contacts.Calibration.from_file(contacts.CALIBRATION_FILE)


def test_a_missing_calibration_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.json is missing"):
        contacts.Calibration.from_file(tmp_path / "missing.json")


def test_physics_options_are_the_calibrated_ones():
    options = contacts.PHYSICS_OPTIONS
    assert options["timestep"] == contacts.TIMESTEP
    assert options["cone"] == "elliptic"
    assert options["integrator"] in {"Euler", "implicitfast"}


@pytest.mark.parametrize("arguments, named", [
    ((0.0, 0.02, 0.0, 0.04), "0.03"),  # pair restitution below the calibrated range
    ((0.0, 1.2, 0.0, 0.5), "1.2"),  # a material restitution above 1
    ((0.0, -0.1, 0.0, 0.5), "-0.1"),
    ((-0.1, 0.5, 0.2, 0.5), "-0.1"),  # negative friction
    ((0.2, 0.5, -0.3, 0.5), "-0.3"),
    ((math.nan, 0.5, 0.2, 0.5), "nan"),
    ((0.2, 0.5, 0.2, math.nan), "nan"),
    ((0.2, math.inf, 0.2, 0.5), "inf"),
    ((0.2, "bouncy", 0.2, 0.5), "bouncy"),
])
def test_bad_input_raises_value_error_naming_the_value(arguments, named):
    with pytest.raises(ValueError, match=named):
        contacts.pair_attributes(*arguments)


def test_restitution_outside_the_range_is_rejected_by_the_helpers():
    low, high = contacts.RESTITUTION_RANGE
    with pytest.raises(ValueError, match="calibrated range"):
        contacts.solref_for_restitution(low - 0.01)
    with pytest.raises(ValueError, match="nan"):
        contacts.damping_for_restitution(math.nan)
    assert contacts.solref_for_restitution(high)[1] == pytest.approx(-contacts.DAMPING_GRID[-1])


def test_scene_wedge_pairs_keep_the_impact_class_through_set_physics():
    import phyplan_envs
    from phyplan_envs.realism import nominal_physics

    env = phyplan_envs.PhyPlanEnv("Bounce")
    scene, model = env._scene, env._scene.model
    wedge_geoms = [g for entry in scene.tools[0].values() for g in entry.impact_geoms]
    wedge_pairs = np.isin(model.pair_geom2, wedge_geoms)
    assert wedge_pairs.any() and not wedge_pairs.all()
    assert np.all(model.pair_solref[wedge_pairs, 0] == -contacts.IMPACT.stiffness)
    assert np.all(model.pair_solref[~wedge_pairs, 0] == -contacts.STANDARD.stiffness)
    compiled = model.pair_solref.copy()
    env._simulator.set_physics(nominal_physics(scene))
    np.testing.assert_allclose(model.pair_solref, compiled)
