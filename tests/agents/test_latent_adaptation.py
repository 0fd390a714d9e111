"""PhyPlan-LatentAdapt: the latent physics of a description, its inference from trials, and the agent."""
import dataclasses
import functools

import gymnasium as gym
import numpy as np
import pytest
import torch

import phyplan_envs  # noqa: F401  (registers the envs)
from phyplan_agents.phyplan.agent import PhyPlanConfig
from phyplan_agents.phyplan.latent_adaptation import LatentAdaptConfig, LatentPhysicsInference, LatentPhysicsPrior, \
    PerMaterialInference, PhyPlanLatentAdaptAgent, material_keys, trial_materials, with_latent_physics, \
    with_material_physics
from phyplan_agents.phyplan.proxy import make_proxy
from tests.support.phyplan_runs import play_one_context, tiny

torch.set_num_threads(1)

ENTRY_POINT = "phyplan_agents.phyplan.latent_adaptation:PhyPlanLatentAdaptAgent"


@pytest.fixture(scope="module")
def slide():
    """Slide's description where the materials are declared uncertain (exact perception: the
    object's start stays the catalog's, so a proxy of the description is the nominal one)."""
    env = gym.make("phyplan/Slide-v0", setting="realistic", perception="exact")
    yield env.unwrapped.description
    env.close()


def _materials(description):
    """Every friction and restitution the description carries, by where it lives."""
    return {"object": description.object.material,
            **{f"fixture {f.name}": f.material for f in description.fixtures},
            **{f"tool {v.option}": v.material for v in description.tool_catalog},
            **{f"choice {c.name}": c.frictions for c in description.material_choices}}


def _trials(description, physics, n=4, seed=0):
    """``n`` trials of the reference construction at random controls, landing where the proxy of
    ``physics`` predicts (no scatter): (tools, controls, outcomes)."""
    construction = tuple(description.reference_construction)
    used = list(description.layout.used_by(construction))
    unit = np.random.default_rng(seed).random((n, len(used)))
    controls = description.layout.fill(description.layout.from_unit(unit, used), used)
    tools = np.array([construction] * n)
    return tools, controls, make_proxy(with_latent_physics(description, *physics)).outcomes(tools, controls)


def test_latent_physics_changes_only_the_materials_and_never_the_original(slide):
    before = _materials(slide)
    scaled = with_latent_physics(slide, 1.1, 0.05)
    assert _materials(slide) == before  # the original is untouched
    for key, material in _materials(scaled).items():
        if key.startswith("choice"):
            np.testing.assert_allclose(material, [1.1 * f for f in before[key]])
        else:
            assert material.friction == pytest.approx(1.1 * before[key].friction)
            assert material.restitution == pytest.approx(min(before[key].restitution + 0.05, 1.0))
    assert with_latent_physics(slide, 1.0, -2.0).object.material.restitution == 0.0  # clipped into [0, 1]
    with pytest.raises(ValueError, match="-0.5"):
        with_latent_physics(slide, -0.5, 0.0)
    with pytest.raises(ValueError, match="nan"):
        with_latent_physics(slide, 1.0, float("nan"))
    strip = dict(object=None, fixtures=None, tool_catalog=None, material_choices=None)
    # Every other field is the same object; the changed ones differ only in their materials.
    assert dataclasses.replace(scaled, **strip) == dataclasses.replace(slide, **strip)
    assert [dataclasses.replace(f, material=None) for f in scaled.fixtures] == \
        [dataclasses.replace(f, material=None) for f in slide.fixtures]


def test_inference_recovers_a_friction_scale_and_stays_nominal_without_evidence(slide):
    # With the restitution known (a one-point d grid), s = 1.15 is recovered to within half a grid step.
    known_restitution = LatentPhysicsPrior(restitution_shifts=(0.0,))
    inference = LatentPhysicsInference(make_proxy(slide), known_restitution)
    s, d = inference.infer(*_trials(slide, (1.15, 0.0)))
    assert abs(s - 1.15) < 0.035 and d == 0.0
    # No trial, or trials that land where the nominal proxy says: the nominal physics.
    full = LatentPhysicsInference(make_proxy(slide))
    tools, controls, outcomes = _trials(slide, (1.0, 0.0))
    assert full.infer(tools[:0], controls[:0], outcomes[:0]) == (1.0, 0.0)
    assert full.infer(tools, controls, outcomes) == (1.0, 0.0)
    # A landing a metre off (the puck fell off the table) is another outcome: no physics is fitted to it.
    fell = outcomes.copy()
    fell[0] += [1.0, 0.0]
    assert full.infer(tools, controls, fell) == (1.0, 0.0)
    assert len(full.seconds) == 3 and max(full.seconds) < 2.0


def test_the_map_of_the_full_grid_predicts_the_true_landings(slide):
    """A weaker strike (lower restitution) and a higher friction both shorten a slide: on the full
    grid the MAP may trade one for the other, but its predictions must match the truth's."""
    inference = LatentPhysicsInference(make_proxy(slide))
    tools, controls, outcomes = _trials(slide, (1.15, 0.0))
    physics = inference.infer(tools, controls, outcomes)
    nominal_error = np.linalg.norm(inference.proxy((1.0, 0.0)).outcomes(tools, controls) - outcomes, axis=1)
    map_error = np.linalg.norm(inference.proxy(physics).outcomes(tools, controls) - outcomes, axis=1)
    assert physics[0] > 1.0 and map_error.max() < 0.3 * nominal_error.max()


def test_the_prior_takes_the_declared_ranges_and_an_exact_declaration_keeps_the_nominal_physics(slide):
    declared = LatentPhysicsInference(make_proxy(slide)).latent
    assert declared.friction_sd == pytest.approx(0.2 / np.sqrt(3)) and declared.restitution_sd == pytest.approx(0.08 / np.sqrt(3))
    assert LatentPhysicsPrior(friction_sd=0.3).declared_by(slide.tolerances).friction_sd == 0.3  # an explicit one stays
    with pytest.raises(ValueError, match="declared_by"):
        LatentPhysicsPrior().penalty((1.0, 0.0))
    exact = dataclasses.replace(slide, tolerances=dataclasses.replace(slide.tolerances, friction_scale=0.0,
                                                                      restitution_shift=0.0))
    tools, controls, outcomes = _trials(slide, (1.15, 0.0))  # evidence of a rougher table
    assert LatentPhysicsInference(make_proxy(slide)).infer(tools, controls, outcomes)[0] > 1.0
    assert LatentPhysicsInference(make_proxy(exact)).infer(tools, controls, outcomes) == (1.0, 0.0)


@pytest.mark.parametrize("change, name", [
    (dict(friction_scales=(0.9, 1.1)), "friction_scales"),  # no nominal value
    (dict(friction_scales=(1.0, -0.5)), "friction_scales"),
    (dict(restitution_shifts=(0.0, float("nan"))), "restitution_shifts"),
    (dict(friction_sd=float("nan")), "friction_sd"),
    (dict(restitution_sd=-1.0), "restitution_sd"),
])
def test_bad_latent_priors_are_refused_by_name(change, name):
    with pytest.raises(ValueError, match=name):
        LatentPhysicsPrior(**change)


def test_the_agent_is_registered_and_plays_a_context_in_the_harness(tmp_path):
    from phyplan_agents import get_agent
    spec = get_agent("phyplan-latentadapt")
    assert spec.entry_point == ENTRY_POINT and not spec.ablation
    with pytest.raises(ValueError, match="adapt=False"):
        PhyPlanLatentAdaptAgent(LatentAdaptConfig(adapt=True))
    with pytest.raises(TypeError, match="LatentAdaptConfig"):
        PhyPlanLatentAdaptAgent(PhyPlanConfig(adapt=False))
    context = play_one_context("phyplan-latentadapt", functools.partial(PhyPlanLatentAdaptAgent, tiny(
        PhyPlanLatentAdaptAgent.preset)), "Slide", tmp_path, trials=3, setting="realistic")
    diagnostics = context["diagnostics"]
    assert len(context["trials"]) >= 1 and 0.75 <= diagnostics["friction_scale"] <= 1.25
    assert "mode_switches" in diagnostics  # ModelAdapt's diagnostics are kept
    if len(context["trials"]) > 1:  # an inference ran after each trial but the last
        assert 0 < diagnostics["inference_s"] < 2.0
        assert sum(trial["proxy_calls"] for trial in context["trials"]) > 0


def _material_trials(description, physics, n=4, seed=0):
    """As :func:`_trials`, landing where the proxy of per-material ``physics`` predicts."""
    tools, controls, _ = _trials(description, (1.0, 0.0), n, seed)
    return tools, controls, make_proxy(with_material_physics(description, physics)).outcomes(tools, controls)


def test_per_material_physics_changes_only_the_listed_materials(slide):
    keys = material_keys(slide)
    assert keys[0] == "object" and "fixture:table" in keys and "tool:pendulum_12" in keys and "choice:0:5" in keys
    changed = with_material_physics(slide, {"tool:pendulum_12": (1.0, -0.05), "choice:0:2": (1.1, 0.0)})
    before, after = _materials(slide), _materials(changed)
    pendulum = next(v.option for v in slide.tool_catalog if v.name == "pendulum_12")
    assert after[f"tool {pendulum}"].restitution == pytest.approx(before[f"tool {pendulum}"].restitution - 0.05)
    np.testing.assert_allclose(after["choice " + slide.material_choices[0].name],
                               [f * (1.1 if j == 2 else 1.0) for j, f in
                                enumerate(before["choice " + slide.material_choices[0].name])])
    assert {k: v for k, v in after.items() if k not in (f"tool {pendulum}", "choice " + slide.material_choices[0].name)} \
        == {k: v for k, v in before.items() if k not in (f"tool {pendulum}", "choice " + slide.material_choices[0].name)}
    assert _materials(with_material_physics(slide, dict.fromkeys(keys, (1.1, 0.05)))) == \
        _materials(with_latent_physics(slide, 1.1, 0.05))  # one latent for all: the shared physics
    with pytest.raises(ValueError, match="tool:wedge_99"):
        with_material_physics(slide, {"tool:wedge_99": (1.0, 0.0)})
    with pytest.raises(ValueError, match="-1"):
        with_material_physics(slide, {"object": (-1.0, 0.0)})


def test_trial_materials_are_the_object_fixtures_and_what_the_trials_used(slide):
    tools, _, _ = _trials(slide, (1.0, 0.0), n=2)
    option, choice = int(tools[0][0]), int(tools[0][1])
    name = next(v.name for v in slide.tool_catalog if v.option == option)
    assert trial_materials(slide, tools) == ("object", "fixture:table", f"tool:{name}", f"choice:0:{choice}")


def test_per_material_inference_moves_the_tried_material_and_leaves_the_untried_nominal(slide):
    tools, controls, _ = _trials(slide, (1.0, 0.0))
    chosen = f"choice:0:{int(tools[0][1])}"
    truth = {chosen: (1.2, 0.0)}  # a rougher table option; every other material nominal
    tools, controls, outcomes = _material_trials(slide, truth)
    inference = PerMaterialInference(make_proxy(slide))
    physics = dict(inference.infer(tools, controls, outcomes))
    assert set(physics) <= set(trial_materials(slide, tools)) and chosen in physics
    assert physics[chosen][0] > 1.0 and physics[chosen][1] == 0.0  # an option has no restitution axis
    nominal_error = np.linalg.norm(make_proxy(slide).outcomes(tools, controls) - outcomes, axis=1)
    map_error = np.linalg.norm(inference.material_proxy(tuple(sorted(physics.items()))).outcomes(tools, controls)
                               - outcomes, axis=1)
    assert map_error.max() < 0.3 * nominal_error.max()
    # The options no trial picked keep their catalog friction in the proxy planned on.
    planned = inference.material_proxy(tuple(sorted(physics.items()))).description
    picked = int(chosen.split(":")[2])
    assert [f for j, f in enumerate(planned.material_choices[0].frictions) if j != picked] == \
        [f for j, f in enumerate(slide.material_choices[0].frictions) if j != picked]
    # No trial, or trials where the nominal proxy is right: every material nominal.
    tools, controls, outcomes = _trials(slide, (1.0, 0.0))
    assert inference.infer(tools[:0], controls[:0], outcomes[:0]) == ()
    assert inference.infer(tools, controls, outcomes) == ()
    assert inference.calls > 0
    # Where the description declares the materials exact, every material stays nominal whatever the trials.
    exact = dataclasses.replace(slide, tolerances=dataclasses.replace(slide.tolerances, friction_scale=0.0,
                                                                      restitution_shift=0.0))
    assert PerMaterialInference(make_proxy(exact)).infer(*_material_trials(slide, truth)) == ()
    with pytest.raises(ValueError, match="sweeps"):
        PerMaterialInference(make_proxy(slide), sweeps=0)


def test_the_per_material_agent_is_registered_and_plays_a_context_in_the_harness(tmp_path):
    from phyplan_agents import get_agent
    from phyplan_agents.phyplan.latent_adaptation import PhyPlanMaterialAdaptRobustAgent
    spec = get_agent("phyplan-materialadapt-robust")
    assert spec.ablation and spec.entry_point.endswith(":PhyPlanMaterialAdaptRobustAgent")
    preset = PhyPlanMaterialAdaptRobustAgent.preset
    assert preset.per_material and not PhyPlanLatentAdaptAgent.preset.per_material
    with pytest.raises(ValueError, match="per_material"):
        LatentAdaptConfig(per_material="yes")
    context = play_one_context("phyplan-materialadapt-robust", functools.partial(PhyPlanMaterialAdaptRobustAgent, tiny(
        preset)), "Bounce", tmp_path, trials=3, setting="realistic")
    diagnostics = context["diagnostics"]
    assert isinstance(diagnostics["materials"], str) and "friction_scale" not in diagnostics
    if len(context["trials"]) > 1:
        assert all(key.split("=")[0] in ("object", *(f"tool:{v.name}" for v in
                   gym.make("phyplan/Bounce-v0").unwrapped.description.tool_catalog))
                   for key in diagnostics["materials"].split())
