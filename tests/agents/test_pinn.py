"""Skill PINNs: the hard initial-condition constraint, training, the latent mode, shipped weights."""
import math

import numpy as np
import pytest
import torch

from phyplan_agents.phyplan.pinn import CollisionModel, SkillPINN, WEIGHTS_DIR, load_collision_model, load_skill
from phyplan_agents.phyplan.pinn.lab import skill_scenes
from phyplan_agents.phyplan.pinn.network import envelope
from phyplan_agents.phyplan.pinn.skill_models import GRAVITY, slide_spec, swing_spec, throw_spec
from phyplan_agents.phyplan.pinn.training import (Dataset, TrainingConfig, collocation_over, data_loss, physics_loss,
                                          rms_error, train)

SPECS = {"swing": swing_spec, "slide": slide_spec, "throw": throw_spec}


@pytest.fixture(autouse=True)
def one_thread():
    torch.set_num_threads(1)


def _swing_exact(theta0: torch.Tensor, t: torch.Tensor, steps: int = 2000) -> torch.Tensor:
    """theta(t) from rest by RK4 on theta'' = -(g / L) sin theta."""
    h = t / steps
    theta, omega = theta0.double().clone(), torch.zeros_like(theta0, dtype=torch.float64)
    k = GRAVITY / 0.3
    for _ in range(steps):
        a1, b1 = omega, -k * torch.sin(theta)
        a2, b2 = omega + h / 2 * b1, -k * torch.sin(theta + h / 2 * a1)
        a3, b3 = omega + h / 2 * b2, -k * torch.sin(theta + h / 2 * a2)
        a4, b4 = omega + h * b3, -k * torch.sin(theta + h * a3)
        theta, omega = theta + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4), omega + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
    return theta


def test_envelope_has_zero_value_and_slope_at_zero():
    t = torch.zeros(1, requires_grad=True)
    (slope,) = torch.autograd.grad(envelope(t).sum(), t)
    assert envelope(t).item() == 0.0 and slope.item() == 0.0


@pytest.mark.parametrize("name", SPECS)
def test_untrained_network_meets_initial_position_and_velocity(name):
    torch.manual_seed(0)
    spec = SPECS[name]()
    model = SkillPINN(spec)
    inputs = spec.sample_inputs(64, torch.Generator().manual_seed(1))
    inputs["t"] = torch.zeros(64)
    s, s_t, _ = model.derivatives(inputs)
    full = model.full_inputs(inputs)
    torch.testing.assert_close(s, spec.initial_position(full))
    torch.testing.assert_close(s_t, spec.initial_velocity(full))


@pytest.mark.parametrize("name", SPECS)
def test_training_reduces_physics_and_data_loss(name):
    spec = SPECS[name]()
    generator = torch.Generator().manual_seed(0)
    # Data from the skill's own ODE (a few exact states), so the test needs no MuJoCo run.
    inputs = spec.sample_collocation(200, generator)
    exact = {"swing": lambda x: _swing_exact(x["theta0"], x["t"], 200)[:, None].float(),
             "slide": lambda x: (x["v0"] * x["t"] - 0.5 * x["mu"] * GRAVITY * x["t"] ** 2)[:, None],
             "throw": lambda x: torch.stack([x["vz0"] * x["t"] - 0.5 * GRAVITY * x["t"] ** 2, x["vh0"] * x["t"]], 1)}
    if name == "swing":
        inputs["omega0"] = torch.zeros(200)
    dataset = Dataset(inputs, exact[name](inputs))
    torch.manual_seed(0)
    model = SkillPINN(spec)
    collocation = spec.sample_collocation(300, generator)
    history = train(model, dataset, TrainingConfig(steps=200, learning_rate=2e-3, log_every=200), collocation)
    first, last = history[0], history[-1]
    assert last.physics < 0.5 * first.physics
    assert last.data < 0.5 * first.data


def test_latent_mode_estimates_friction_from_a_mujoco_slide():
    spec = slide_spec(latent_friction=True)
    arrays = skill_scenes.record_slide(mus=np.array([0.45]), v0s=np.array([2.5]))
    dataset = Dataset.from_arrays(spec, arrays)
    torch.manual_seed(0)
    model = SkillPINN(spec)
    assert model.latent["mu"].item() == pytest.approx(0.25)
    config = TrainingConfig(steps=500, n_collocation=400, log_every=500)
    train(model, dataset, config, collocation_over(dataset, config.n_collocation, torch.Generator().manual_seed(0)))
    assert model.latent["mu"].item() == pytest.approx(0.45, abs=0.05)


def test_shipped_weights_are_small_and_load():
    for name in SPECS:
        path = WEIGHTS_DIR / f"{name}.pt"
        assert path.stat().st_size < 100_000
        model = load_skill(name)
        assert model.metrics["steps"] > 0
    assert (WEIGHTS_DIR / "collision.json").stat().st_size < 100_000


def test_shipped_swing_matches_the_pendulum_equation():
    model = load_skill("swing")
    theta0 = torch.linspace(math.pi / 12, math.pi / 2, 16, dtype=torch.float64)
    t = torch.linspace(0.02, 0.35, 16, dtype=torch.float64)
    predicted = model({"t": t, "theta0": theta0, "omega0": torch.zeros_like(t)})[:, 0]
    assert (predicted - _swing_exact(theta0, t)).abs().max() < 5e-3  # rad


def test_shipped_slide_matches_constant_deceleration_and_stops():
    model = load_skill("slide")
    mu = torch.tensor([0.2, 0.3, 0.45, 0.55], dtype=torch.float64)
    v0 = torch.tensor([3.5, 1.0, 2.5, 4.0], dtype=torch.float64)
    stop_time = v0 / (mu * GRAVITY)
    for fraction in (0.3, 0.7, 1.0, 1.5):
        t = fraction * stop_time
        expected = v0 * t.clamp(max=stop_time) - 0.5 * mu * GRAVITY * t.clamp(max=stop_time) ** 2
        predicted = model({"t": t, "mu": mu, "v0": v0})[:, 0]
        assert ((predicted - expected).abs() / expected).max() < 0.02


def test_shipped_throw_matches_the_parabola():
    model = load_skill("throw")
    generator = torch.Generator().manual_seed(3)
    x = {k: v.double() for k, v in model.spec.sample_collocation(256, generator).items()}
    state, rate = model.state_and_rate(x)
    t = x["t"]
    assert (state[:, 0] - (x["vz0"] * t - 0.5 * GRAVITY * t ** 2)).abs().max() < 5e-3
    assert (state[:, 1] - x["vh0"] * t).abs().max() < 5e-3
    assert (rate[:, 0] - (x["vz0"] - GRAVITY * t)).abs().max() < 2e-2


def test_collision_model_fits_impacts_and_bounces_frictionlessly():
    impacts = skill_scenes.record_impacts(restitutions=(0.3, 0.7), speeds=(1.0, 4.0), repeats=2,
                                          impact_classes=(False,))
    model = CollisionModel.fit(impacts)
    e = model.restitution(torch.tensor([0.3, 0.5, 0.7]), torch.tensor([2.0, 2.0, 2.0]))
    assert torch.all(e > 0.1) and torch.all(e < 0.95) and e[0] < e[1] < e[2]
    # A vertical drop on a 45-degree incline: tangential speed kept, normal speed reversed times e.
    normal = torch.tensor([[0.0, -1.0, 1.0]], dtype=torch.float64) / math.sqrt(2)
    velocity = torch.tensor([[0.0, 0.0, -4.0]], dtype=torch.float64)
    _, out = model.bounce(torch.zeros(1, 3, dtype=torch.float64), velocity, normal, torch.tensor([0.5]), 0.0)
    e_eff = model.restitution(torch.tensor([0.5]), torch.tensor([4.0 / math.sqrt(2)]))
    expected = torch.tensor([0.0, -(1 + e_eff.item()) * 2, -(1 - e_eff.item()) * 2], dtype=torch.float64)
    torch.testing.assert_close(out[0], expected, atol=1e-9, rtol=0)


def test_shipped_collision_model_agrees_with_the_skill_lab_incline_and_wall():
    model = load_collision_model()
    incline = skill_scenes.record_incline(restitutions=(0.45,), drop_speeds=(4.0,))
    normal = torch.tensor([[0.0, -1.0, 1.0]], dtype=torch.float64) / math.sqrt(2)
    velocity = torch.tensor([[0.0, 0.0, -incline["speed"][0]]], dtype=torch.float64)
    exit_point, out = model.bounce(torch.zeros(1, 3, dtype=torch.float64), velocity, normal, torch.tensor([0.45]),
                                   GRAVITY)
    assert out[0, 1].item() == pytest.approx(incline["vy"][0], abs=0.1)
    assert out[0, 2].item() == pytest.approx(incline["vz"][0], abs=0.1)
    assert exit_point[0, 1].item() == pytest.approx(incline["dy"][0], abs=3e-3)  # it slides while in contact
    wall = skill_scenes.record_wall(restitutions=(0.55,), speeds=(2.0,))
    velocity = torch.tensor([[wall["speed"][0], 0.0, 0.0]], dtype=torch.float64)
    _, out = model.bounce(torch.zeros(1, 3, dtype=torch.float64), velocity,
                          torch.tensor([[-1.0, 0.0, 0.0]], dtype=torch.float64), torch.tensor([0.55]), GRAVITY)
    assert out[0, 0].item() == pytest.approx(wall["vx"][0], abs=0.05)
    assert out[0, 2].item() == pytest.approx(wall["dvz"][0], abs=0.02)  # gravity acts during the contact


def test_collision_model_has_the_wedges_impact_class_tables():
    impacts = skill_scenes.record_impacts(restitutions=(0.3, 0.7), speeds=(1.0, 4.0), repeats=2)
    model = CollisionModel.fit(impacts)
    assert model.classes == ("standard", "impact")
    nominal, speed = torch.tensor([0.5, 0.5]), torch.tensor([2.0, 2.0])
    duration = model.duration(nominal, speed, torch.tensor([False, True]))
    assert duration[0] > 6e-3 and duration[1] < 2.5e-3  # the impact class is 4 times stiffer
    e = model.restitution(nominal, speed, torch.tensor([False, True]))
    assert torch.all((e - 0.5).abs() < 0.03)
    standard_only = CollisionModel.fit({k: v[impacts["impact"] == 0] for k, v in impacts.items()})
    assert standard_only.classes == ("standard",)
    with pytest.raises(ValueError, match="no impact-class tables"):
        standard_only.duration(nominal, speed, torch.tensor([False, True]))


def test_shipped_collision_model_follows_a_wedge_incline_bounce():
    """The lag a soft contact puts on the exit point is the impact class's on a wedge, not the standard one's."""
    model = load_collision_model()
    incline = skill_scenes.record_incline(restitutions=(0.45,), drop_speeds=(6.0,), impact=True)
    normal = torch.tensor([[0.0, -1.0, 1.0]], dtype=torch.float64) / math.sqrt(2)
    velocity = torch.tensor([[0.0, 0.0, -incline["speed"][0]]], dtype=torch.float64)
    at = torch.zeros(1, 3, dtype=torch.float64)
    exit_point, out = model.bounce(at, velocity, normal, torch.tensor([0.45]), GRAVITY, torch.tensor([True]))
    assert exit_point[0, 1].item() == pytest.approx(incline["dy"][0], abs=1e-3)
    assert out[0, 1].item() == pytest.approx(incline["vy"][0], abs=0.05)
    assert out[0, 2].item() == pytest.approx(incline["vz"][0], abs=0.05)
    standard_exit, _ = model.bounce(at, velocity, normal, torch.tensor([0.45]), GRAVITY)
    assert abs(standard_exit[0, 1].item() - incline["dy"][0]) > 1e-2  # the standard tables lag by centimetres


def test_skill_lab_throw_is_a_parabola():
    arrays = skill_scenes.record_throw(n_trajectories=2)
    t = arrays["t"]
    assert np.abs(arrays["dz"] - (arrays["vz0"] * t - 0.5 * GRAVITY * t ** 2)).max() < 5e-3
    assert np.abs(arrays["dh"] - arrays["vh0"] * t).max() < 1e-6


def test_data_and_physics_losses_are_zero_for_the_exact_solution_shape():
    spec = throw_spec()
    model = SkillPINN(spec)
    with torch.no_grad():
        for p in model.net.parameters():
            p.zero_()
    inputs = spec.sample_collocation(32, torch.Generator().manual_seed(0))
    dataset = Dataset(inputs, torch.stack([inputs["vz0"] * inputs["t"], inputs["vh0"] * inputs["t"]], 1))
    assert data_loss(model, dataset).item() == pytest.approx(0.0, abs=1e-10)
    assert rms_error(model, dataset) == pytest.approx(0.0, abs=1e-5)
    # A zero correction leaves gravity unexplained: the residual is g / g = 1 on dz.
    assert physics_loss(model, inputs).item() == pytest.approx(0.5, rel=1e-4)
