"""Bounce: the simulated landing range against the rigid-impact prediction, per wedge and drop height.

    python benchmarks/bounce_range.py [--heights 31] [--yaws 0.0 0.4 -2.5]

The ball (radius r) falls from rest at ``drop_height`` h above the origin onto a 45-degree wedge
whose incline passes over the origin. Its centre first is r from the incline plane at the exact
height z_c = plate_thickness + incline_half_span * tan(a) + r / cos(a) (a the incline angle;
``description.TOOL_GEOMETRY``). The rigid prediction is a frictionless, instantaneous impact there
with the pair restitution e (the mean of the ball's and the wedge's, the value the contacts are
calibrated to): the normal velocity is reversed and scaled by e, the tangential one kept; then free
flight until the ball touches the floor (centre at z = r). The simulated range is the distance of
the trial's outcome (the ball's centre at its first floor contact) from the origin.

Where the predicted flight passes within r of the wedge's base plate (the ball clips the plate
instead of reaching the floor: the lowest drops onto the least elastic wedge) the error is shown in
brackets and left out of the largest error.

Two contact settings are measured on the same scene: ``impact`` (as shipped: the wedge pairs use
``contacts.IMPACT``, stepped with its substeps) and ``standard`` (the wedge pairs set back to
``contacts.STANDARD`` and no substeps: the contacts before the impact class existed).
"""
from __future__ import annotations

import argparse
import math

import numpy as np

import phyplan_envs
from phyplan_envs import catalog, contacts
from phyplan_envs.description import TOOL_GEOMETRY
from phyplan_envs.tasks.bounce import DROP_HEIGHT

GRAVITY = 9.81
FAR_GOAL = (4.5, 4.5)
SHOWN_HEIGHTS = tuple(np.round(np.arange(DROP_HEIGHT.low, DROP_HEIGHT.high + 1e-9, 0.5), 2))


def first_contact_height(radius: float) -> float:
    """Height of the ball centre when it first touches the incline above the origin."""
    wedge = TOOL_GEOMETRY["wedge"]
    angle = wedge["incline_angle"]
    surface = wedge["plate_thickness"] + wedge["incline_half_span"] * math.tan(angle)
    return surface + radius / math.cos(angle)


def rigid_flight(height: float, restitution: float, radius: float) -> tuple[float, bool]:
    """(predicted range, whether the flight clips the base plate) of a rigid frictionless bounce."""
    wedge = TOOL_GEOMETRY["wedge"]
    angle = wedge["incline_angle"]
    z_contact = first_contact_height(radius)
    v = math.sqrt(2 * GRAVITY * (height - z_contact))
    v_normal, v_tangent = v * math.cos(angle), v * math.sin(angle)
    # Incline normal (sin a, cos a) and downhill tangent (cos a, -sin a) in (exit direction, up).
    horizontal = restitution * v_normal * math.sin(angle) + v_tangent * math.cos(angle)
    vertical = restitution * v_normal * math.cos(angle) - v_tangent * math.sin(angle)
    fall = z_contact - radius
    flight = (vertical + math.sqrt(vertical ** 2 + 2 * GRAVITY * fall)) / GRAVITY
    t = np.linspace(0.0, flight, 2001)
    s, z = horizontal * t, z_contact + vertical * t - 0.5 * GRAVITY * t ** 2
    # Distance from the centre to the plate (|s| <= half side, below its top), in the vertical plane.
    edge, top = 0.5 * wedge["plate_side"], wedge["plate_thickness"]
    gap = np.where(s <= edge, z - top, np.hypot(s - edge, np.maximum(z - top, 0.0)))
    return horizontal * flight, bool(np.any(gap < radius - 1e-6))


def use_standard_contacts(env: phyplan_envs.PhyPlanEnv) -> None:
    """Give every wedge pair of ``env`` the standard contact class and turn off the substeps."""
    scene, model = env._scene, env._scene.model
    ball = env.task.object.material
    for option, entry in scene.tools[0].items():
        restitution = contacts.pair_restitution(ball.restitution, catalog.tool_variant(option).material.restitution)
        for pair in np.flatnonzero(np.isin(model.pair_geom2, entry.impact_geoms)):
            model.pair_solref[pair] = contacts.STANDARD.solref_for_restitution(restitution)
            model.pair_solimp[pair] = contacts.STANDARD.solimp
    env._simulator.impact_substeps = 1


def range_errors(env: phyplan_envs.PhyPlanEnv, option: int, heights: np.ndarray,
                 yaws: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Percent range errors (heights x yaws) of one wedge, and which heights clip the plate."""
    ball = env.task.object
    restitution = contacts.pair_restitution(ball.material.restitution,
                                            catalog.tool_variant(option).material.restitution)
    layout = env.description.layout
    errors, clips = np.zeros((len(heights), len(yaws))), np.zeros(len(heights), dtype=bool)
    for i, height in enumerate(heights):
        expected, clips[i] = rigid_flight(float(height), restitution, ball.radius)
        for j, yaw in enumerate(yaws):
            controls = layout.midpoint.copy()
            controls[layout.index("slot1_wedge_yaw")] = yaw
            controls[layout.index("drop_height")] = height
            env.reset(options={"goal": FAR_GOAL})
            info = env.step({"tools": np.array([option]), "controls": controls})[4]
            if info["event"] != "floor":
                raise RuntimeError(f"wedge {option}, drop height {height}, yaw {yaw}: the trial ended "
                                   f"with {info['event']!r}, not on the floor")
            errors[i, j] = 100 * (np.linalg.norm(info["outcome"]) / expected - 1)
    return errors, clips


def table(setting: str, heights: np.ndarray, yaws: tuple[float, ...]) -> tuple[list[str], float]:
    """Markdown rows of one contact setting and the largest |error| outside plate clips."""
    env = phyplan_envs.PhyPlanEnv("Bounce")
    if setting == "standard":
        use_standard_contacts(env)
    shown = [int(np.argmin(np.abs(heights - h))) for h in SHOWN_HEIGHTS]
    lines = [f"| wedge (pair e) | " + " | ".join(f"h = {heights[i]:g}" for i in shown)
             + f" | largest error ({len(heights)} heights) |", "|---|" + "---|" * (len(shown) + 1)]
    worst = 0.0
    for option in catalog.options_of_kind(catalog.ToolKind.WEDGE):
        errors, clips = range_errors(env, option, heights, yaws)
        extreme = errors[np.arange(len(heights)), np.argmax(np.abs(errors), axis=1)]  # worst yaw
        cells = [f"({extreme[i]:+.1f})" if clips[i] else f"{extreme[i]:+.1f}" for i in shown]
        largest = float(np.abs(extreme[~clips]).max())
        worst = max(worst, largest)
        e = contacts.pair_restitution(env.task.object.material.restitution,
                                      catalog.tool_variant(option).material.restitution)
        lines.append(f"| {option} ({e:.2f}) | " + " | ".join(cells) + f" | {largest:.1f} |")
    return lines, worst


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--heights", type=int, default=31, help="drop heights, evenly over the control's range")
    parser.add_argument("--yaws", type=float, nargs="+", default=[0.0, 0.4, -2.5], help="wedge yaws (rad)")
    parser.add_argument("--settings", nargs="+", choices=("impact", "standard"), default=["standard", "impact"])
    args = parser.parse_args()
    if args.heights < 2:
        parser.error(f"--heights={args.heights}: at least 2 (the ends of the drop-height range)")
    heights = np.linspace(DROP_HEIGHT.low, DROP_HEIGHT.high, args.heights)
    z_contact = first_contact_height(phyplan_envs.TASKS["Bounce"].object.radius)
    print(f"Range error (simulated / rigid prediction - 1, %, worst of yaws {', '.join(f'{y:g}' for y in args.yaws)}); "
          f"first contact at z = {z_contact:.5f} m.")
    for setting in args.settings:
        lines, worst = table(setting, heights, tuple(args.yaws))
        print(f"\nContact setting `{setting}` (largest error {worst:.1f} %):\n")
        print("\n".join(lines))


if __name__ == "__main__":
    main()
