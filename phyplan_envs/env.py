"""The one generic environment class: a task's scene, one set-and-release trial per ``step``."""
from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec

from phyplan_envs import catalog
from phyplan_envs.description import ParsedAction, TaskDescription, TrialStatus, describe, parse_action, reward
from phyplan_envs.perception import Estimates, RGBDSensor, SensorNoise, perceive
from phyplan_envs.physics import Trajectory, TrialResult, TrialSimulator
from phyplan_envs.realism import (Actuation, ContextSeeds, RealismConfig, ScenePhysics, declared_tolerances, draw_physics,
                                  nominal_physics, resolve_setting)
from phyplan_envs.rendering import make_renderer
from phyplan_envs.scene import build_scene
from phyplan_envs.seeding import env_context_root
from phyplan_envs.task import Task
from phyplan_envs.tasks import get_task

# No object can travel farther than this in a trial (speeds stay below 5 m/s for 4 s), so the
# observation bounds below are never reached; they are finite to please RL libraries.
OUTCOME_BOUND = 20.0
REWARD_BOUND = 200.0  # 1 - (OUTCOME_BOUND + goal distance) / (smallest goal distance ~ 0.2 m)


def has_display() -> bool:
    """Whether a window can open: always off Linux; on Linux, when an X11 or Wayland display is set."""
    return not sys.platform.startswith("linux") or bool(os.environ.get("DISPLAY")
                                                        or os.environ.get("WAYLAND_DISPLAY"))


def action_space(description: TaskDescription) -> spaces.Dict:
    """``Dict(tools=MultiDiscrete, controls=Box)`` with the controls in physical units."""
    layout = description.layout
    return spaces.Dict({
        "tools": spaces.MultiDiscrete(np.array(description.constructions.option_counts, dtype=np.int64)),
        "controls": spaces.Box(low=layout.low.astype(np.float32), high=layout.high.astype(np.float32),
                               dtype=np.float32),
    })


class PhyPlanEnv(gym.Env):
    """A PhyPlan task as a Gymnasium environment: one episode is one context, one step one trial.

    The documentation of each task (spaces, goal, reward, episode end) is its task class's
    docstring, e.g. :class:`phyplan_envs.tasks.Launch`; ``env.unwrapped.task.__doc__`` shows it.

    :param task: a registered task's name ("Launch", "Slide", "Bounce", "Bridge", "Ricochet", or another
        package's, :mod:`phyplan_envs.tasks`) or a :class:`Task`, described with the reference construction
        it declares (its registered id, ``gym.make``, also resolves one it leaves to the oracle search:
        :mod:`phyplan_envs.registration`).
    :param max_trials: trials per context before the episode truncates (the paper's budget: 5).
    :param render_mode: ``None``, ``"rgb_array"`` (``render()`` returns an image) or ``"human"`` (a MuJoCo
        viewer window shows the scene after ``reset`` and every trial in real time; needs a display).
    :param record_trials: render every trial at ``render_fps`` into ``info["frames"]``.
    :param width: rendered image width in pixels.
    :param height: rendered image height in pixels.
    :param setting: ``"ideal"`` (exact perception, exact execution, catalog physics) or
        ``"realistic"`` (the paper's: camera perception, actuation noise and per-context physics at
        their default magnitudes); see ``docs/realistic.md``.
    :param perception: ``"exact"`` or ``"camera"``; ``None`` takes the setting's. ``"exact"``: ``obs``
        and the description carry the true goal and object start; ``"camera"``: they carry what
        :func:`phyplan_envs.perception.perceive` estimates from the task's RGB-D workspace camera
        (noisy) at reset (``docs/perception.md``). The reward always uses the truth.
    :param actuation_noise: scale of the execution error (0 off, 1 default); ``None``: the setting's.
    :param physics_variation: scale of the per-context draw of the true materials and bob masses
        around the catalog's (0 off, 1 default); ``None``: the setting's.
    :param terminate_on_success: end the episode at the first trial that reaches the goal (the
        RL convention); ``False`` plays all ``max_trials`` trials, as the paper's evaluation does.
    :param image_observations: add the workspace camera's ``rgb`` (H, W, 3) uint8 and ``depth``
        (H, W) float32 metres (0: invalid pixel) taken at reset to ``obs``, for pixel-based agents.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, task: str | Task = "Launch", max_trials: int = 5, render_mode: str | None = None,
                 record_trials: bool = False, width: int = 480, height: int = 360, setting: str = "ideal",
                 perception: str | None = None, actuation_noise: float | None = None,
                 physics_variation: float | None = None, terminate_on_success: bool = True,
                 image_observations: bool = False):
        if isinstance(task, str):
            task = get_task(task)()
        if not isinstance(max_trials, (int, np.integer)) or max_trials < 1:
            raise ValueError(f"max_trials must be a positive integer, got {max_trials!r}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        if render_mode == "human" and not has_display():
            raise ValueError("render_mode='human' opens a window, but there is no display (DISPLAY and "
                             "WAYLAND_DISPLAY are unset): use render_mode='rgb_array' for images")
        if not isinstance(terminate_on_success, (bool, np.bool_)):
            raise ValueError(f"terminate_on_success must be True or False, got {terminate_on_success!r}")
        self.realism: RealismConfig = resolve_setting(setting, perception, actuation_noise, physics_variation)
        self.terminate_on_success = bool(terminate_on_success)
        self._init_kwargs = dict(task=task, max_trials=int(max_trials), render_mode=render_mode,
                                 record_trials=record_trials, width=width, height=height, setting=setting,
                                 perception=perception, actuation_noise=actuation_noise,
                                 physics_variation=physics_variation, terminate_on_success=terminate_on_success,
                                 image_observations=image_observations)
        self.task = task
        self.max_trials = int(max_trials)
        self._spec: EnvSpec | None = None
        self.render_mode = render_mode
        self.record_trials = bool(record_trials)
        self._width, self._height = int(width), int(height)
        self._scene = build_scene(task)
        described = describe(task, self._scene.fixtures)
        # The setting's datasheet figures are public; what a context draws is not (see realism).
        self.description: TaskDescription = dataclasses.replace(
            described, tolerances=declared_tolerances(self.realism, described.layout))
        self._simulator = TrialSimulator(self._scene, self.description.layout)
        self.action_space = action_space(self.description)
        self.observation_space = spaces.Dict({
            "goal": spaces.Box(-5.0, 5.0, (2,), np.float32),
            "object_start": spaces.Box(-5.0, 5.0, (3,), np.float32),
            "last_outcome": spaces.Box(-OUTCOME_BOUND, OUTCOME_BOUND, (2,), np.float32),
            "last_reward": spaces.Box(-REWARD_BOUND, 1.0, (1,), np.float32),
            "trials_left": spaces.Box(0.0, float(self.max_trials), (1,), np.float32),
        })
        self._set_up_perception(bool(image_observations))
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None  # the human-mode window, opened at the first frame it shows
        self._next_view_time = 0.0
        self._camera = mujoco.MjvCamera()
        for key, value in task.camera.items():
            setattr(self._camera, key, value)
        self._goal = np.zeros(2)
        self._start = np.array(task.object.start, dtype=float)
        self._trials_used = 0
        self._best_reward = -math.inf
        self._last_outcome = np.zeros(2)
        self._last_reward = 0.0
        self._episode_over = True
        self._first_success_trial = 0  # 0: no success yet (an int on every step, as vector envs need)
        # The realistic setting's per-context state (see _draw_context).
        self._context_root: np.random.SeedSequence | None = None
        self._context: ContextSeeds | None = None
        self._physics: ScenePhysics = nominal_physics(self._scene)
        self._actuation: Actuation | None = None

    # --- Gymnasium API ----------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        goal = options.pop("goal", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; the only option is 'goal'")
        if goal is None:
            self._goal = self.task.sample_goal(self.np_random)
        else:
            goal = np.asarray(goal, dtype=float)
            if goal.shape != (2,) or not np.all(np.isfinite(goal)):
                raise ValueError(f"options['goal'] must be a finite (x, y), got {goal!r}")
            self._goal = goal.copy()
        self._trials_used = 0
        self._best_reward = -math.inf
        self._last_outcome = np.zeros(2)
        self._last_reward = 0.0
        self._episode_over = False
        self._first_success_trial = 0
        if not self.realism.ideal:
            self._draw_context(seed)
        self._show_empty_scene()
        self._sense_context()
        if self.render_mode == "human":
            self._show_in_viewer()
        return self._observation(), {"goal": self._goal.copy()}

    def step(self, action):
        if self._episode_over:
            raise RuntimeError("the episode is over (success or trial budget spent): call reset()")
        parsed = parse_action(self.description, action)
        executed, placement_offsets = self._execute(parsed)
        frames: list[np.ndarray] = []
        duplicate = self.description.constructions.duplicate(parsed.tool_options)
        if duplicate is not None:
            result, invalid = None, f"tool option {duplicate} is used in two slots: one tool cannot be in two places"
        else:
            result, invalid = self._simulate(parsed, executed, placement_offsets, frames), ""
        status = TrialStatus.INVALID if result is None else result.event
        outcome = self._start[:2].copy() if result is None else result.outcome
        value = float(reward(outcome, self._goal, self._start[:2])) if status.has_outcome() else 0.0
        self._trials_used += 1
        self._best_reward = max(self._best_reward, value)
        self._last_outcome, self._last_reward = outcome.copy(), value
        half = self.task.goal.half_size
        success = status.has_outcome() and bool(np.all(np.abs(outcome - self._goal) <= half))
        if success and not self._first_success_trial:
            self._first_success_trial = self._trials_used
        terminated = success and self.terminate_on_success
        truncated = not terminated and self._trials_used >= self.max_trials
        self._episode_over = terminated or truncated
        info = self._trial_info(parsed, executed, placement_offsets, result, status, outcome, success, invalid)
        if self.record_trials:
            info["frames"] = frames
        return self._observation(), value, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self._render_frame()
        if self.render_mode == "human":
            self._show_in_viewer()
        return None

    def close(self):
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._sensor is not None:
            self._sensor.close()

    @property
    def spec(self) -> EnvSpec | None:
        """The spec ``gym.make`` set, with ``max_episode_steps`` = ``max_trials``; ``None`` outside ``gym.make``.

        The env truncates itself after ``max_trials`` trials, so the ids are registered without a
        ``TimeLimit`` (one fixed at the default 5 would cut ``gym.make(id, max_trials=10)`` short);
        the spec still tells wrappers such as ``TimeAwareObservation`` the episode length.
        """
        return self._spec

    @spec.setter
    def spec(self, spec: EnvSpec | None) -> None:
        self._spec = None if spec is None else dataclasses.replace(spec, max_episode_steps=self.max_trials)

    # --- pickling: rebuild the compiled model rather than serialise it ----------------------------
    def __getstate__(self):
        state = {name: getattr(self, name) for name in
                 ("_goal", "_start", "_trials_used", "_best_reward", "_last_outcome", "_last_reward",
                  "_episode_over", "_first_success_trial", "_context_root", "_context", "_perceived",
                  "_images", "_spec")}
        return {"init_kwargs": self._init_kwargs, "episode": state,
                "rng": None if self._np_random is None else self._np_random.bit_generator.state,
                "seed": self._np_random_seed}

    def __setstate__(self, state):
        self.__init__(**state["init_kwargs"])
        for name, value in state["episode"].items():
            setattr(self, name, value)
        self._describe_perceived()
        if state["rng"] is not None:
            self._np_random, _ = gym.utils.seeding.np_random()
            self._np_random.bit_generator.state = state["rng"]
            self._np_random_seed = state["seed"]
        if self._context is not None:
            self._apply_context()

    # --- internals --------------------------------------------------------------------------------
    @property
    def goal(self) -> np.ndarray:
        """The current context's goal centre (x, y)."""
        return self._goal.copy()

    def _observation(self) -> dict[str, np.ndarray]:
        observation = {
            "goal": (self._goal if self._perceived is None else self._perceived.goal).astype(np.float32),
            "object_start": np.asarray(self.description.object.start, dtype=np.float32),
            "last_outcome": self._last_outcome.astype(np.float32),
            "last_reward": np.array([self._last_reward], dtype=np.float32),
            "trials_left": np.array([self.max_trials - self._trials_used], dtype=np.float32),
        }
        if self.image_observations:  # copies: a caller may keep or change what it was given
            observation["rgb"], observation["depth"] = (image.copy() for image in self._images)
        return observation

    # --- perception: the workspace camera and what it estimates -----------------------------------
    def _set_up_perception(self, image_observations: bool) -> None:
        camera_perception = self.realism.perception == "camera"
        self.image_observations = image_observations
        self._exact_description = self.description
        self._perceived: Estimates | None = None
        self._images: tuple[np.ndarray, np.ndarray] | None = None  # kept only for image observations
        placement = self.task.workspace_camera
        self._sensor: RGBDSensor | None = None
        if camera_perception or image_observations:
            noise = SensorNoise() if camera_perception else None
            self._sensor = RGBDSensor(self._scene.model, self._scene.workspace_camera, placement.width,
                                      placement.height, noise)
        if image_observations:
            # Noise can push a reading past the sensor's range by a few centimetres.
            depth_bound = 2 * self._sensor.depth_range[1]
            self.observation_space["rgb"] = spaces.Box(0, 255, (placement.height, placement.width, 3), np.uint8)
            self.observation_space["depth"] = spaces.Box(0.0, depth_bound, (placement.height, placement.width),
                                                         np.float32)

    def _sense_context(self) -> None:
        """At reset: take the workspace camera's images and, with camera perception, the estimates."""
        if self._sensor is None:
            return
        camera_perception = self.realism.perception == "camera"
        # The context's own noise stream: the same frame for every agent, whatever it did before.
        rng = self._context.perception() if camera_perception else None
        rgb, depth = self._sensor.capture(self._simulator.data, rng)
        self._images = (rgb, depth) if self.image_observations else None
        if camera_perception:
            self._perceived = perceive(rgb, depth, self._sensor.camera(self._simulator.data), self._exact_description)
        self._describe_perceived()

    def _describe_perceived(self) -> None:
        """The description agents see: the object's start as perceived (exact without estimates)."""
        if self._perceived is None:
            self.description = self._exact_description
            return
        start = tuple(float(v) for v in self._perceived.object_start)
        self.description = dataclasses.replace(
            self._exact_description, object=dataclasses.replace(self._exact_description.object, start=start))

    def _draw_context(self, seed: int | None) -> None:
        """Split the context's seed into its streams and draw what stays fixed within the context.

        ``reset(seed=s)`` restarts the sequence of context seeds at ``s``; each later ``reset()``
        takes the next one. The draws never touch ``np_random``, so the goals are the ideal
        setting's.
        """
        if seed is not None or self._context_root is None:
            self._context_root = env_context_root(seed, self.task.name)
        self._context = ContextSeeds(self._context_root.spawn(1)[0])
        self._apply_context()

    def _apply_context(self) -> None:
        """The context's true physics (set on the model) and its actuation offsets."""
        realism, seeds = self.realism, self._context
        if realism.physics_variation > 0:
            self._physics = draw_physics(self._scene, seeds.physics(), realism.physics_variation)
            self._simulator.set_physics(self._physics)
        if realism.actuation_noise > 0:
            self._actuation = Actuation(self._scene, self.description.layout, seeds, realism.actuation_noise)

    def _material_frictions(self, parsed: ParsedAction) -> tuple[float, ...]:
        return tuple(frictions[i] for frictions, i in zip(self._physics.choice_frictions, parsed.material_indices))

    def _execute(self, parsed: ParsedAction) -> tuple[np.ndarray, np.ndarray | None]:
        """(executed controls, placement offsets or None) for the commanded (clipped) controls: the
        only place where what the robot does may differ from what it was told (ideal: they are equal)."""
        if self._actuation is None:
            return parsed.controls.copy(), None
        return self._actuation.execute(parsed.controls, self._trials_used)

    def _simulate(self, parsed: ParsedAction, executed: np.ndarray, placement_offsets: np.ndarray | None,
                  frames: list[np.ndarray]) -> TrialResult:
        self._simulator.set_up(self._goal, parsed.tool_options, self._material_frictions(parsed), executed,
                               placement_offsets)
        self._start = self._simulator.object_position()
        shows = []  # what to do with each frame: record it, show it in the viewer
        if self.record_trials:
            shows.append(lambda: frames.append(self._render_frame()))
        if self.render_mode == "human":
            shows.append(self._show_in_viewer)
        if not shows:
            return self._simulator.run()
        frame_period = 1.0 / self.metadata["render_fps"]
        next_frame = [0.0]

        def show_frame() -> None:
            for show in shows:
                show()

        def capture(data: mujoco.MjData) -> None:
            if data.time >= next_frame[0] + frame_period:
                next_frame[0] += frame_period
                show_frame()

        show_frame()
        result = self._simulator.run(on_chunk=capture)
        if self.render_mode == "human":
            self._show_in_viewer()  # the trial's final state stays on screen until the next trial
        return result

    def _trial_info(self, parsed: ParsedAction, executed: np.ndarray, placement_offsets: np.ndarray | None,
                    result: TrialResult | None, status: TrialStatus, outcome: np.ndarray, success: bool,
                    invalid: str) -> dict[str, Any]:
        task, physics = self.task, self._physics
        tools = []
        for slot, option in zip(task.slots, parsed.tool_options):
            variant = catalog.tool_variant(option)
            entry = {"slot": slot.name, "option": option, "tool": variant.name}
            if variant.kind is not catalog.ToolKind.EMPTY:
                material = physics.tool(option)
                entry.update(friction=material.friction, restitution=material.restitution)
                if variant.kind is catalog.ToolKind.PENDULUM:
                    entry["bob_mass"] = physics.bob_masses[option]
                entry["pair_friction"], entry["pair_restitution"] = physics.pair(material)
            tools.append(entry)
        materials = dict(zip((choice.name for choice in task.material_choices), self._material_frictions(parsed)))
        return {
            "trial": self._trials_used,
            "goal": self._goal.copy(),
            "outcome": outcome.copy(),
            "success": success,
            "best_reward": self._best_reward,
            "regret": 1.0 - self._best_reward,
            "event": status,
            "invalid": invalid,
            "warnings": () if result is None else result.warnings,
            "construction": parsed.construction,
            "commanded_controls": parsed.controls.copy(),
            "executed_controls": executed.copy(),
            "placement_offsets": (np.zeros((len(task.slots), 2)) if placement_offsets is None
                                  else placement_offsets.copy()),
            "clipped": parsed.clipped,
            "tool_params": tools,
            "material_params": materials,
            "first_success_trial": self._first_success_trial,
            "object_params": {"mass": task.object.mass, "friction": physics.object.friction,
                              "restitution": physics.object.restitution},
            "trajectory": Trajectory.from_rows([]) if result is None else result.trajectory,
            "sim_time": 0.0 if result is None else result.sim_time,
        }

    def _show_empty_scene(self) -> None:
        """Put the scene in its pre-trial state (no tools placed) for ``render`` after ``reset``."""
        self._simulator.set_up(self._goal, (0,) * len(self.task.slots),
                               tuple(choice.frictions[0] for choice in self.task.material_choices),
                               self.description.layout.midpoint)

    def _show_in_viewer(self) -> None:
        """Show the scene's current state in the human-mode window, at most ``render_fps`` frames per
        wall-clock second, so that a trial plays in real time."""
        if self._viewer is None:
            import mujoco.viewer  # it loads GLFW, which only the human mode needs

            self._viewer = mujoco.viewer.launch_passive(self._scene.model, self._simulator.data,
                                                        show_left_ui=False, show_right_ui=False)
            with self._viewer.lock():
                for key, value in self.task.camera.items():
                    setattr(self._viewer.cam, key, value)
        time.sleep(max(0.0, self._next_view_time - time.monotonic()))
        self._viewer.sync()
        self._next_view_time = time.monotonic() + 1.0 / self.metadata["render_fps"]

    def _render_frame(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = make_renderer(self._scene.model, height=self._height, width=self._width)
        self._renderer.update_scene(self._simulator.data, camera=self._camera)
        return self._renderer.render()
