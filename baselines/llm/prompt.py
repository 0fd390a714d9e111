"""The task in words: the first message of a context, the feedback after each trial and the reply format.

Everything here is built from the task's public :class:`TaskDescription` and the observation, never
from the simulator. See the prompt of any task and context with::

    python -m baselines.llm.prompt --task Bridge --tools --context 3
"""
from __future__ import annotations

import argparse
import dataclasses

import gymnasium as gym
import numpy as np

import phyplan_envs
from phyplan_agents import Action, ConstructionControls, Observation, TaskDescription, context_goal
from phyplan_envs.description import ToolKind, ToolVariant, options_of_kind


# --- the task in words ----------------------------------------------------------------------------------------
def _xyz(values) -> str:
    return "(" + ", ".join(f"{v:.3f}" for v in values) + ")"


def _materials(material) -> str:
    return f"friction {material.friction:g}, restitution {material.restitution:g}"


def describe_tool_kind(task: TaskDescription, kind: ToolKind) -> str:
    """What a tool of one kind is and does, with the catalog's geometry."""
    geometry = task.tool_geometry.get(kind.value, {})
    if kind is ToolKind.PENDULUM:
        return (f"a pendulum whose pivot is {geometry['pivot_height']:g} m above its mount and whose "
                f"{geometry['bob_side']:g} m cubic bob hangs {geometry['length']:g} m below the pivot; released from "
                "rest, the bob strikes the object at the bottom of its arc")
    if kind is ToolKind.WEDGE:
        return (f"a 45-degree wedge: a {geometry['plate_side']:g} m square plate with an incline rising to "
                f"{geometry['top_height']:g} m and a back wall; a ball falling onto the incline bounces off sideways")
    if kind is ToolKind.BRIDGE:
        return (f"a bridge: a deck {geometry['deck_length']:g} m long and {geometry['deck_width']:g} m wide, top at "
                f"z = {geometry['deck_top']:g} m, with side rails, that a sliding puck can cross")
    return "empty (nothing is placed)"


def _variant_parameters(variant: ToolVariant) -> str:
    mass = f"bob mass {variant.bob_mass:g} kg, " if variant.bob_mass is not None else ""
    return f"{mass}{_materials(variant.material)}"


def _describe_fixtures(task: TaskDescription) -> list[str]:
    lines, convex_pieces = [], {}
    for fixture in task.fixtures:
        if fixture.shape == "box":
            centre, half = np.array(fixture.position), np.array(fixture.size)
            extent = ", ".join(f"{axis} from {lo:.3f} to {hi:.3f}"
                               for axis, lo, hi in zip("xyz", centre - half, centre + half))
            lines.append(f"- {fixture.name}: a box with {extent} ({_materials(fixture.material)})")
        elif fixture.shape == "cylinder":
            (x, y, z), (radius, half_height) = fixture.position, fixture.size
            lines.append(f"- {fixture.name}: an upright cylinder of radius {radius:.3f} m centred at "
                         f"({x:.3f}, {y:.3f}), z from {z - half_height:.3f} to {z + half_height:.3f} "
                         f"({_materials(fixture.material)})")
        else:  # convex pieces of one body (e.g. Bridge's platform): one line for the whole body
            convex_pieces.setdefault(fixture.name, []).append(fixture)
    for name, pieces in convex_pieces.items():
        vertices = np.concatenate([np.reshape(p.size, (-1, 3)) + p.position for p in pieces])
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        radii = np.linalg.norm(vertices[:, :2], axis=1)
        lines.append(f"- {name}: a solid of {len(pieces)} convex pieces within x from {low[0]:.3f} to {high[0]:.3f}, "
                     f"y from {low[1]:.3f} to {high[1]:.3f}, z from {low[2]:.3f} to {high[2]:.3f}, at distances "
                     f"{radii.min():.3f} to {radii.max():.3f} m from the origin ({_materials(pieces[0].material)})")
    return lines or ["- nothing but the floor"]


def _describe_control(control) -> str:
    return (f"- {control.name} ({control.unit}, from {control.low:.4f} to {control.high:.4f}): "
            f"{control.description}")


def _example_reply(names: tuple[str, ...]) -> str:
    return "{" + ", ".join(f'"{name}": <number>' for name in names) + "}"


def task_prompt(task: TaskDescription, obs: Observation, trials: int, choose_tools: bool) -> str:
    """The first message of a context: the task, the scene, the tools, the controls, the feedback, the format."""
    thing = task.object.kind
    start = np.asarray(obs["object_start"], dtype=float)
    goal_xy = np.asarray(obs["goal"], dtype=float)
    goal = task.goal
    lines = [
        "You control a robot in a physics simulation (MuJoCo). Units: metres, kilograms, seconds, radians; "
        "z points up and the floor top is z = 0.",
        "",
        f"Task ({task.name}): {task.summary}",
        "",
        "Scene:",
        f"- the {thing} (radius {task.object.radius:g} m, mass {task.object.mass:g} kg, "
        f"{_materials(task.object.material)}) starts at rest with its centre at {_xyz(start)}",
        *_describe_fixtures(task),
        "",
        "Slots (places where a tool can go):",
        *(f"- {slot.name}: {slot.description}" for slot in task.slots),
        "",
    ]
    if choose_tools:
        lines += _tool_choice_section(task)
    else:
        lines += ["Tools (fixed for you):",
                  *_reference_tools(task),
                  "", "Controls you choose:",
                  *(_describe_control(task.controls[i]) for i in ConstructionControls(task).indices), ""]
    outcome = (f"where the {thing} first touches the floor or the goal" if task.airborne else
               f"where the {thing} comes to rest, or where it touches the floor if it falls off")
    lines += [
        f"Goal: a {2 * goal.half_size:g} m x {2 * goal.half_size:g} m "
        f"{'open box' if goal.kind == 'box' else 'flat square'} at z = {goal.height:g}, centred at {_xyz(goal_xy)}. "
        f"A trial succeeds when its outcome p is inside it: x within {goal.half_size:g} m of {goal_xy[0]:.3f} "
        f"and y within {goal.half_size:g} m of {goal_xy[1]:.3f}.",
        f"The outcome of a trial is the xy of {outcome}.",
        f"Reward: R = 1 - |p - g| / |s0 - g| with g the goal centre and s0 = {_xyz(start[:2])} the {thing}'s start "
        "(xy): 1 at the goal centre, 0 as far away as the start, negative further.",
        "",
        f"You have {trials} {'trial' if trials == 1 else 'trials'}. After each one you are told the outcome, the "
        f"reward and how the {thing} missed, measured along the line from s0 to g:",
        "- GOAL: it ended inside the goal;",
        "- WRONG HALF: it ended behind its start, on the side away from the goal;",
        "- LEFT / RIGHT by d m: it ended d metres left / right of that line, looking from s0 towards g;",
        "- FELL SHORT / OVERSHOT by d m: it ended d metres before / beyond the goal along that line.",
        "",
        reply_format(task, choose_tools),
    ]
    return "\n".join(lines)


def _reference_tools(task: TaskDescription) -> list[str]:
    lines = []
    for slot, option in zip(task.slots, task.reference_construction):
        variant = task.tool_catalog[option]
        parameters = f" ({_variant_parameters(variant)})" if variant.kind is not ToolKind.EMPTY else ""
        lines.append(f"- {slot.name} holds tool {option}: {describe_tool_kind(task, variant.kind)}{parameters}")
    return lines


def _tool_choice_section(task: TaskDescription) -> list[str]:
    layout = task.layout
    extras = set(layout.extra_indices)
    usage = []  # which controls a tool of each kind uses in each slot, from the description itself
    for kind in (ToolKind.WEDGE, ToolKind.PENDULUM, ToolKind.BRIDGE):
        for index, slot in enumerate(task.slots):
            construction = tuple(options_of_kind(kind)[0] if j == index else 0 for j in range(len(task.slots)))
            names = [layout.names[i] for i in layout.used_by(construction) if i not in extras]
            usage.append(f"- a {kind.value} in {slot.name} uses {' and '.join(names)}")
    lines = ["Tool catalog (you choose one option per slot; each physical tool exists once, so a tool other "
             "than 0 may appear in only one slot):",
             "- tool 0: empty (nothing is placed)"]
    for kind in (ToolKind.WEDGE, ToolKind.PENDULUM, ToolKind.BRIDGE):
        variants = [task.tool_catalog[option] for option in options_of_kind(kind)]
        lines.append(f"- tools {variants[0].option}-{variants[-1].option}: {describe_tool_kind(task, kind)}; "
                     + "; ".join(f"tool {v.option}: {_variant_parameters(v)}" for v in variants))
    lines.append("")
    if task.material_choices:
        lines += ["Material choices (you choose one value of each):",
                  *(f"- {choice.name}: {choice.description}; one of {', '.join(f'{f:g}' for f in choice.frictions)}"
                    for choice in task.material_choices), ""]
    lines += ["Controls (you give exactly the ones your construction uses):",
              *(_describe_control(control) for control in task.controls), "",
              "Controls a construction uses:", *usage,
              *(f"- {task.controls[i].name} is always used" for i in sorted(extras)),
              "- an empty slot (tool 0) uses none", ""]
    return lines


def reply_format(task: TaskDescription, choose_tools: bool) -> str:
    """The reply format the model must follow (stated in the first message and in every re-ask)."""
    if not choose_tools:
        example = _example_reply(ConstructionControls(task).names)
        return ("Reply format: you may reason first, but end your reply with one JSON object that gives one number "
                f"per control, exactly these names: {example}")
    tools = ", ".join(f'"{slot.name}": <tool option>' for slot in task.slots)
    materials = ", ".join(f'"{choice.name}": <value>' for choice in task.material_choices)
    example = f'{{"tools": {{{tools}}}, ' + (f'"materials": {{{materials}}}, ' if materials else "") + \
        '"controls": {"<control name>": <number>, ...}}'
    return ("Reply format: you may reason first, but end your reply with one JSON object that gives the tool option "
            "(an integer) of every slot" + (", the value of every material choice" if materials else "") +
            f" and one number per control your construction uses: {example}")


# --- feedback after a trial (docs/algorithms.md section 6) --------------------------------------------------
@dataclasses.dataclass(frozen=True)
class MissReport:
    """How a trial's outcome p missed the goal g, measured along the line from the start s0 to g.

    :param along_track_m: projection of p - g on the unit vector from s0 to g: < 0 fell short, > 0 overshot.
    :param cross_track_m: the perpendicular component, > 0 left and < 0 right as seen from s0 looking at g.
    :param wrong_half: p lies behind s0 (projection of p - s0 on the s0 -> g direction < 0).
    :param in_goal: p lies inside the goal square.
    """

    along_track_m: float
    cross_track_m: float
    wrong_half: bool
    in_goal: bool

    def text(self) -> str:
        """The feedback labels, e.g. ``"LEFT by 0.042 m, FELL SHORT by 0.130 m"`` or ``"GOAL"``."""
        if self.in_goal:
            return "GOAL"
        labels = ["WRONG HALF"] if self.wrong_half else []
        # A component that rounds to 0.000 m is on target: naming a side for it would mislead.
        if round(abs(self.cross_track_m), 3) > 0:
            side = "LEFT" if self.cross_track_m > 0 else "RIGHT"
            labels.append(f"{side} by {abs(self.cross_track_m):.3f} m")
        if round(abs(self.along_track_m), 3) > 0:
            direction = "OVERSHOT" if self.along_track_m > 0 else "FELL SHORT"
            labels.append(f"{direction} by {abs(self.along_track_m):.3f} m")
        return ", ".join(labels)


def miss_report(start_xy: np.ndarray, goal_xy: np.ndarray, outcome_xy: np.ndarray, goal_half_size: float) -> MissReport:
    """The :class:`MissReport` of an outcome, for a goal square of half side ``goal_half_size``."""
    start_xy, goal_xy, outcome_xy = (np.asarray(v, dtype=float)[:2] for v in (start_xy, goal_xy, outcome_xy))
    distance = float(np.linalg.norm(goal_xy - start_xy))
    if distance < 1e-9:
        raise ValueError(f"the start {start_xy} is the goal {goal_xy}: no direction to measure a miss along")
    towards_goal = (goal_xy - start_xy) / distance
    left_of_track = np.array([-towards_goal[1], towards_goal[0]])  # +90 degrees, z up
    error = outcome_xy - goal_xy
    return MissReport(
        along_track_m=float(error @ towards_goal),
        cross_track_m=float(error @ left_of_track),
        wrong_half=bool((outcome_xy - start_xy) @ towards_goal < 0),
        in_goal=bool(np.all(np.abs(error) <= goal_half_size)),
    )


def describe_action(task: TaskDescription, action: Action, choose_tools: bool) -> str:
    """What a trial played, in the prompt's names: the controls (and for ``llm-tools`` the tools and materials)."""
    construction = tuple(int(o) for o in action["tools"])
    controls = ConstructionControls(task, construction)
    values = ", ".join(f"{name} = {action['controls'][i]:.4f}" for name, i in zip(controls.names, controls.indices))
    if not choose_tools:
        return values
    n_slots = len(task.slots)
    tools = ", ".join(f"{slot.name} = tool {option}" for slot, option in zip(task.slots, construction))
    materials = ", ".join(f"{choice.name} = {choice.frictions[index]:g}"
                          for choice, index in zip(task.material_choices, construction[n_slots:]))
    return "; ".join(part for part in (tools, materials, values) if part)


def trial_feedback(task: TaskDescription, trial: int, played: str, outcome_xy: np.ndarray, report: MissReport,
                   reward: float, best_reward: float, trials_left: int) -> str:
    """The message after trial number ``trial``: what was played, where the object ended, how it missed,
    the reward, and (unless it was the last or it scored) the request for the next trial."""
    feedback = (f"Trial {trial} result: {played}. The {task.object.kind} ended at {_xyz(outcome_xy)}: "
                f"{report.text()}. Reward {reward:.3f} (best so far {best_reward:.3f}).")
    if trials_left > 0 and not report.in_goal:
        feedback += (f" {trials_left} {'trial' if trials_left == 1 else 'trials'} left. "
                     f"Trial {trial + 1}: reply with your choice.")
    return feedback


def main(argv: list[str] | None = None) -> None:
    """Print the first prompt of a context, to see exactly what the model is told."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--task", default="Launch", choices=phyplan_envs.TASK_NAMES)
    parser.add_argument("--tools", action="store_true",
                        help="the llm-tools prompt (the model chooses the construction)")
    parser.add_argument("--context", type=int, default=0, help="context index of the test split (default: 0)")
    args = parser.parse_args(argv)
    env = gym.make(phyplan_envs.ENV_ID_OF[args.task])
    obs, _ = env.reset(options={"goal": context_goal(args.task, "test", args.context)})
    print(task_prompt(env.unwrapped.description, obs, int(obs["trials_left"][0]), choose_tools=args.tools))
    env.close()


if __name__ == "__main__":
    main()
