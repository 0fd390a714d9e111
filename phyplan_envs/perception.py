"""Camera perception: a fixed RGB-D workspace camera, a depth-sensor noise model and a classical
pipeline that estimates the goal centre and the object's start from one RGB-D frame.

The pieces, each usable on its own (``docs/perception.md`` explains them and their constants):

* :class:`CameraModel`: pinhole intrinsics and world <- camera extrinsics, ``project`` and
  ``back_project`` (MuJoCo's convention: the camera looks along its -z axis, +y is image up).
* :class:`SensorNoise`: what a structured-light / stereo depth camera does to a perfect image
  (axial noise growing with the square of the range, millimetre quantisation, dropped pixels,
  RGB read noise), drawn from a :class:`numpy.random.Generator` the caller passes.
* :class:`RGBDSensor`: renders a compiled scene's fixed camera as RGB + depth (metres) within the
  sensor's working range.
* :func:`perceive`: ``segmenter`` masks -> back-projected points -> model fits that know the shapes
  (a square of known size for the goal, the ball's sphere or the puck's cylinder for the object).

No learned vision model is used (the project ships and downloads no model weights):
:class:`ColourSegmenter` thresholds colours. Anything with a ``segment(rgb, depth, description) -> SceneMasks`` method, a
learned detector for instance, can replace it.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import statistics
from typing import Protocol

import mujoco
import numpy as np

from phyplan_envs.description import TaskDescription
from phyplan_envs.rendering import RGBDRenderer


class PerceptionError(RuntimeError):
    """The camera sees too little of the goal or the object to estimate it."""


def look_at_axes(position, target) -> tuple[np.ndarray, np.ndarray]:
    """The camera's x (image right) and y (image up) axes in world coordinates for a camera at
    ``position`` looking at ``target`` with the world's +z up in the image (MuJoCo's ``xyaxes``)."""
    forward = np.asarray(target, dtype=float) - np.asarray(position, dtype=float)
    norm = np.linalg.norm(forward)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    if norm == 0 or np.linalg.norm(right) < 1e-9 * norm:
        raise ValueError(f"a camera at {position} cannot look at {target}: the view direction must be "
                         "non-zero and not vertical")
    right /= np.linalg.norm(right)
    up = np.cross(right, forward / norm)
    return right, up


@dataclasses.dataclass(frozen=True, eq=False)
class CameraModel:
    """A pinhole camera: intrinsics (pixels) and extrinsics (world <- camera).

    Image coordinates (u, v) run right along columns and down along rows; the pixel in row i,
    column j covers [j, j + 1) x [i, i + 1), so its centre is (j + 0.5, i + 0.5). The camera
    frame is MuJoCo's (OpenGL's): x right, y up, looking along -z; ``depth`` is the distance of a
    point in front of the camera along the optical axis (what MuJoCo renders), not along its ray.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    position: np.ndarray  # (3,) the optical centre in world coordinates
    rotation: np.ndarray  # (3, 3) world <- camera: its columns are the camera's x, y, z axes

    def __post_init__(self):
        for name in ("position", "rotation"):
            value = np.array(getattr(self, name), dtype=float)
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        if self.position.shape != (3,) or self.rotation.shape != (3, 3):
            raise ValueError(f"position must be (3,) and rotation (3, 3), got {self.position.shape} and "
                             f"{self.rotation.shape}")

    @classmethod
    def from_mujoco(cls, model: mujoco.MjModel, data: mujoco.MjData, camera_id: int, width: int,
                    height: int) -> "CameraModel":
        """The camera ``camera_id`` of a model (after ``mj_forward``) rendered at ``width`` x ``height``.

        MuJoCo's ``fovy`` fixes the vertical focal length; pixels are square, so fx = fy.
        """
        focal = 0.5 * height / math.tan(math.radians(model.cam_fovy[camera_id]) / 2)
        return cls(focal, focal, width / 2, height / 2, width, height, data.cam_xpos[camera_id].copy(),
                   data.cam_xmat[camera_id].reshape(3, 3).copy())

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (n, 3) -> image coordinates (n, 2) and depths (n,)."""
        local = (np.asarray(points, dtype=float) - self.position) @ self.rotation
        depth = -local[:, 2]
        uv = np.stack([self.cx + self.fx * local[:, 0] / depth, self.cy - self.fy * local[:, 1] / depth], axis=1)
        return uv, depth

    def back_project(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Image coordinates (n, 2) and depths (n,) -> world points (n, 3); the inverse of ``project``."""
        uv, depth = np.asarray(uv, dtype=float), np.asarray(depth, dtype=float)
        local = np.stack([(uv[:, 0] - self.cx) / self.fx * depth, -(uv[:, 1] - self.cy) / self.fy * depth, -depth],
                         axis=1)
        return self.position + local @ self.rotation.T

    def back_project_pixels(self, depth: np.ndarray, mask: np.ndarray,
                            window: tuple[slice, slice] = (slice(None), slice(None))) -> np.ndarray:
        """The world points (n, 3) of the pixel centres where ``mask`` (height, width) is true, in row-major
        order; only those inside ``window`` (a (rows, columns) pair of unit-step slices) when given."""
        if depth.shape != (self.height, self.width) or mask.shape != depth.shape:
            raise ValueError(f"depth {depth.shape} and mask {mask.shape} must be the camera's "
                             f"{(self.height, self.width)}")
        if any(part.step not in (None, 1) or (part.start or 0) < 0 for part in window):
            raise ValueError(f"window must be two slices with non-negative starts and unit steps, got {window!r}")
        rows, cols = np.nonzero(mask[window])
        rows, cols = rows + (window[0].start or 0), cols + (window[1].start or 0)
        return self.back_project(np.stack([cols + 0.5, rows + 0.5], axis=1), depth[rows, cols])


@dataclasses.dataclass(frozen=True)
class SensorNoise:
    """What a consumer structured-light / stereo RGB-D camera does to a perfect image.

    Depth: Gaussian axial noise sigma(z) = sigma_near + growth * (z - near)^2 (the quadratic growth
    of triangulation sensors; the default constants are the axial model measured for the Kinect v1,
    about 1.2 mm at 0.4 m, 6 mm at 2 m, 13 mm at 2.8 m; drawn as in :meth:`apply`), then quantisation
    to ``resolution`` (a 16-bit millimetre depth image), then dropped pixels (depth 0) with
    probability ``dropout``.
    RGB: Gaussian read noise of ``rgb_sigma`` grey levels, rounded and clipped to uint8.
    """

    sigma_near: float = 0.0012  # m
    growth: float = 0.0019  # m / m^2
    near: float = 0.4  # m
    resolution: float = 0.001  # m
    dropout: float = 0.005
    rgb_sigma: float = 2.0  # grey levels of 255

    def depth_sigma(self, depth: np.ndarray) -> np.ndarray:
        """The axial standard deviation (m) at range ``depth`` (m)."""
        return self.sigma_near + self.growth * (np.asarray(depth) - self.near) ** 2

    def apply(self, rgb: np.ndarray, depth: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A noisy copy of an (rgb uint8, depth metres) pair; invalid (0) depth pixels stay invalid.

        The Gaussian draws are table look-ups at uniform 16-bit integers, several times faster on a
        640 x 480 frame than drawing normal variates (``benchmarks/render_cost.py``): the depth noise's
        from 65536 equally likely quantiles of the standard normal (:func:`standard_normal_table`,
        which ends at 4.3 sigma), the RGB read noise, rounded to whole grey levels, from those of the
        rounded Gaussian (:func:`rounded_gaussian_table`).
        """
        noisy = depth + self.depth_sigma(depth) * standard_normal_table()[uniform_levels(rng, depth.shape)]
        noisy = np.round(noisy / self.resolution) * self.resolution
        noisy[(depth <= 0) | (rng.random(depth.shape, dtype=np.float32) < self.dropout)] = 0.0
        offsets = rounded_gaussian_table(self.rgb_sigma)[uniform_levels(rng, rgb.shape)]
        return np.clip(rgb.astype(np.int16) + offsets, 0, 255).astype(np.uint8), noisy.astype(np.float32)


#: How many equally likely entries the quantile tables have: one per 16-bit draw.
QUANTILE_LEVELS = 2 ** 16


def uniform_levels(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniform indices into a quantile table (uint16)."""
    return rng.integers(0, QUANTILE_LEVELS, shape, dtype=np.uint16)


@functools.cache
def standard_normal_table() -> np.ndarray:
    """The standard normal's quantiles at (i + 1/2) / 65536 for i < 65536 (float32, read-only)."""
    inverse = statistics.NormalDist().inv_cdf
    table = np.array([inverse((i + 0.5) / QUANTILE_LEVELS) for i in range(QUANTILE_LEVELS)], dtype=np.float32)
    table.flags.writeable = False
    return table


@functools.lru_cache(maxsize=8)
def rounded_gaussian_table(sigma: float) -> np.ndarray:
    """The quantiles of round(sigma * z), z standard normal, at (i + 1/2) / 65536 for i < 65536 (int16).

    Indexed by uniform 16-bit integers, it draws whole offsets k with the probability
    Phi((k + 1/2) / sigma) - Phi((k - 1/2) / sigma), each to within 1 / 65536.
    """
    if not sigma >= 0 or not math.isfinite(sigma):
        raise ValueError(f"sigma must be finite and >= 0, got {sigma!r}")
    if sigma == 0:
        return np.zeros(QUANTILE_LEVELS, dtype=np.int16)
    reach = math.ceil(8 * sigma) + 1  # beyond 8 sigma the probability is far below 1 / 65536
    offsets = np.arange(-reach, reach + 1)
    cumulative = np.array([0.5 * (1.0 + math.erf((k + 0.5) / (sigma * math.sqrt(2.0)))) for k in offsets])
    levels = (np.arange(QUANTILE_LEVELS) + 0.5) / QUANTILE_LEVELS
    table = offsets[np.minimum(np.searchsorted(cumulative, levels), len(offsets) - 1)].astype(np.int16)
    table.flags.writeable = False
    return table


#: The workspace camera renderer's shadow map and multisampling: a quarter of MuJoCo's default shadow
#: map side (4096) and no multisampling render a frame about 2.7x faster, and the perception error is
#: as good or better but in a few tails (``docs/perception.md``, "Renderer settings").
SENSOR_SHADOW_SIZE = 1024
SENSOR_MULTISAMPLES = 0


class RGBDSensor:
    """A compiled scene's fixed camera rendered as an RGB-D sensor (optionally with its noise).

    Depth is returned only inside the sensor's working range (0.3-6 m by default, that of common
    structured-light cameras); pixels outside it, the sky included, read 0 (invalid).

    :param model: the compiled MuJoCo model.
    :param camera_id: the id of the fixed camera.
    :param width: image width in pixels.
    :param height: image height in pixels.
    :param noise: the sensor's noise model; ``None`` gives perfect images.
    :param depth_range: (min, max) range in metres the sensor measures.
    :param shadow_size: the renderer's shadow map side in texels (:func:`phyplan_envs.rendering.make_renderer`).
    :param multisamples: the renderer's multisampling samples per pixel, 0 for none.
    """

    def __init__(self, model: mujoco.MjModel, camera_id: int, width: int, height: int,
                 noise: SensorNoise | None = None, depth_range: tuple[float, float] = (0.3, 6.0),
                 shadow_size: int = SENSOR_SHADOW_SIZE, multisamples: int = SENSOR_MULTISAMPLES):
        if not 0 < depth_range[0] < depth_range[1]:
            raise ValueError(f"depth_range must be (min, max) with 0 < min < max, got {depth_range!r}")
        self.model, self.camera_id, self.noise = model, camera_id, noise
        self.shadow_size, self.multisamples = shadow_size, multisamples
        self.depth_range = (float(depth_range[0]), float(depth_range[1]))
        self.width, self.height = int(width), int(height)
        self._renderer: RGBDRenderer | None = None

    def camera(self, data: mujoco.MjData) -> CameraModel:
        """The camera's model in the state ``data`` (fixed cameras: the same in every state)."""
        return CameraModel.from_mujoco(self.model, data, self.camera_id, self.width, self.height)

    def capture(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """RGB (height, width, 3) uint8 and depth (height, width) float32 metres of the scene in ``data``.

        With a noise model, ``rng`` draws the noise (required); depth 0 marks an invalid pixel.
        """
        if self._renderer is None:
            # No task has a reflective surface, yet MuJoCo's reflection pass costs time (0 pixels change).
            self._renderer = RGBDRenderer(self.model, self.camera_id, self.height, self.width,
                                          shadow_size=self.shadow_size, multisamples=self.multisamples,
                                          reflections=False)
        rgb, depth = self._renderer.render(data)
        depth[(depth < self.depth_range[0]) | (depth > self.depth_range[1])] = 0.0
        if self.noise is None:
            return rgb, depth.astype(np.float32)
        if rng is None:
            raise ValueError("a noisy sensor needs an rng (numpy.random.Generator) to draw its noise from")
        return self.noise.apply(rgb, depth, rng)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


# --- segmentation ---------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class SceneMasks:
    """Per-pixel masks (height, width bool) of what the estimators need."""

    goal: np.ndarray  # every visible part of the goal (a marker, or a box's walls and floor)
    object: np.ndarray  # the moving object


class Segmenter(Protocol):
    """What finds the goal and the object in an image; a learned detector can take this place."""

    def segment(self, rgb: np.ndarray, depth: np.ndarray, description: TaskDescription) -> SceneMasks: ...


def _channels(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    colour = rgb.astype(np.float32) / np.float32(255.0)
    return colour[..., 0], colour[..., 1], colour[..., 2]


def _value_spread_saturation(r: np.ndarray, g: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # Element-wise over the three planes: the same numbers as max/min over the last axis, 3-4x faster
    # (a reduction over an axis of length 3 is numpy's slow case; this runs at every camera reset).
    value = np.maximum(np.maximum(r, g), b)
    spread = value - np.minimum(np.minimum(r, g), b)
    return value, spread, np.where(value > 0, spread / np.maximum(value, 1e-12), 0.0)


def _hue(r: np.ndarray, g: np.ndarray, b: np.ndarray, value: np.ndarray, spread: np.ndarray) -> np.ndarray:
    safe = np.maximum(spread, 1e-12)
    hue = np.where(value == r, ((g - b) / safe) % 6.0, np.where(value == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0))
    return np.where(spread == 0, 0.0, 60.0 * hue)


def hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees in [0, 360)), saturation and value (in [0, 1]) of a uint8 RGB image."""
    r, g, b = _channels(rgb)
    value, spread, saturation = _value_spread_saturation(r, g, b)
    return _hue(r, g, b, value, spread), saturation, value


@dataclasses.dataclass(frozen=True)
class ColourSegmenter:
    """Classical segmentation by colour thresholds in HSV, for the scenes' known paint.

    The goal is red (a box's floor inside its red walls is pink: the same hue, paler); the ball is
    yellow; the puck is a dark blue-grey, darker and more saturated than any shadow of the grey
    floor or the beige fixtures.
    """

    red_hue: float = 20.0  # degrees either side of 0
    goal_saturation: float = 0.12
    goal_value: float = 0.3
    yellow_hue: tuple[float, float] = (45.0, 75.0)
    yellow_saturation: float = 0.5
    puck_hue: tuple[float, float] = (200.0, 280.0)
    puck_saturation: float = 0.12
    puck_value: float = 0.35

    def segment(self, rgb: np.ndarray, depth: np.ndarray, description: TaskDescription) -> SceneMasks:
        r, g, b = _channels(rgb)
        value, spread, saturation = _value_spread_saturation(r, g, b)
        ball = description.object.kind == "ball"
        # Both masks need a saturated colour, and most of a frame (the grey floor) is not: the hue,
        # the costly part, is computed only at the pixels that pass the lower saturation threshold.
        # The same float32 operations on those pixels give the same masks as on the whole image.
        candidates = np.nonzero(saturation >= min(self.goal_saturation,
                                                  self.yellow_saturation if ball else self.puck_saturation))
        r, g, b, value, spread, saturation = (plane[candidates] for plane in (r, g, b, value, spread, saturation))
        hue = _hue(r, g, b, value, spread)
        red = (np.minimum(hue, 360.0 - hue) <= self.red_hue) & (saturation >= self.goal_saturation) \
            & (value >= self.goal_value)
        if ball:
            obj = (hue >= self.yellow_hue[0]) & (hue <= self.yellow_hue[1]) & (saturation >= self.yellow_saturation)
        else:
            obj = (hue >= self.puck_hue[0]) & (hue <= self.puck_hue[1]) & (saturation >= self.puck_saturation) \
                & (value <= self.puck_value)
        masks = []
        for selected in (red, obj):
            mask = np.zeros(rgb.shape[:2], dtype=bool)
            mask[candidates[0][selected], candidates[1][selected]] = True
            masks.append(mask)
        return SceneMasks(goal=masks[0], object=masks[1])


# --- estimation -----------------------------------------------------------------------------------
MIN_GOAL_PIXELS = 30
MIN_OBJECT_PIXELS = 10
GOAL_SEARCH_HALF_WIDTH = 0.08  # m: how far the centre may lie from the visible pixels' median
GOAL_SEARCH_STEP = 0.002  # m
SURFACE_TOLERANCE = 0.015  # m: a point this close to the goal's surface height lies on that surface
EDGE_TOLERANCE = 0.006  # m: point scatter allowed across the goal's edges (depth noise, mixed pixels)


@dataclasses.dataclass(frozen=True, eq=False)
class Estimates:
    """What :func:`perceive` estimates from one RGB-D frame."""

    goal: np.ndarray  # (2,) the goal square's centre (x, y)
    object_start: np.ndarray  # (3,) the object's centre
    goal_spread: np.ndarray  # (2,) half-extent (m) of the goal centres equally consistent with the image
    goal_pixels: int  # goal pixels with a valid depth
    object_pixels: int  # object pixels with a valid depth


def _square_counts(xy: np.ndarray, origin: np.ndarray, n: int, half: float) -> np.ndarray:
    """(n, n): how many points ``xy`` lie in the square of half-size ``half`` around each centre
    ``origin + GOAL_SEARCH_STEP * (i, j)``, points and half-size rounded to the grid.

    The points are binned on the grid and summed over each square with an integral image.
    """
    reach = int(round(half / GOAL_SEARCH_STEP))
    size = n + 2 * reach
    index = np.floor((xy - origin) / GOAL_SEARCH_STEP + 0.5).astype(int) + reach
    index = index[np.all((index >= 0) & (index < size), axis=1)]
    histogram = np.bincount(index[:, 0] * size + index[:, 1], minlength=size * size).reshape(size, size)
    integral = np.zeros((size + 1, size + 1))
    integral[1:, 1:] = histogram.cumsum(axis=0).cumsum(axis=1)
    low = np.arange(n)
    high = low + 2 * reach + 1
    return integral[np.ix_(high, high)] - integral[np.ix_(low, high)] - integral[np.ix_(high, low)] \
        + integral[np.ix_(low, low)]


def estimate_goal(depth: np.ndarray, goal_mask: np.ndarray, camera: CameraModel,
                  description: TaskDescription) -> tuple[np.ndarray, np.ndarray]:
    """The goal square's centre (and its spread) from the goal's pixels and the depth image.

    The goal's visible footprint is a square of known half-size s lying on the surface at the known
    height. Every centre c on a grid around the goal pixels is scored by the goal points inside the
    square around c minus the other surface points (floor, table) inside it; the other points seen
    on that surface are free space where the goal is not. Occluded parts of the goal give neither:
    a centre that puts the hidden part behind an occluder scores as well as the truth, so the
    estimate is the mean of the best-scoring centres and ``goal_spread`` their half-extent.
    """
    goal = description.goal
    half = goal.half_size + 2 * goal.wall_half_thickness  # a box's walls stand outside its square
    valid = depth > 0
    goal_points = camera.back_project_pixels(depth, goal_mask & valid)
    top = goal.height + goal.wall_height
    goal_points = goal_points[(goal_points[:, 2] > goal.height - SURFACE_TOLERANCE)
                              & (goal_points[:, 2] < top + SURFACE_TOLERANCE)]
    if len(goal_points) < MIN_GOAL_PIXELS:
        raise PerceptionError(f"the goal is not visible: {len(goal_points)} goal pixels with a valid depth "
                              f"at its height, at least {MIN_GOAL_PIXELS} are needed")
    centre0 = np.median(goal_points[:, :2], axis=0)
    reach = GOAL_SEARCH_HALF_WIDTH + half
    corners = centre0 + reach * np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]])
    uv, _ = camera.project(np.column_stack([corners, np.full(4, goal.height)]))
    (u0, v0), (u1, v1) = np.clip(np.floor(uv.min(axis=0)), 0, None).astype(int), np.ceil(uv.max(axis=0)).astype(int)
    # The pixels that can see the floor or table around the goal.
    window = (slice(v0, v1 + 1), slice(u0, u1 + 1))
    surface = camera.back_project_pixels(depth, valid & ~goal_mask, window)
    surface = surface[(np.abs(surface[:, 2] - goal.height) < SURFACE_TOLERANCE)
                      & np.all(np.abs(surface[:, :2] - centre0) < reach, axis=1)]
    n = 2 * int(round(GOAL_SEARCH_HALF_WIDTH / GOAL_SEARCH_STEP)) + 1
    origin = centre0 - GOAL_SEARCH_HALF_WIDTH
    score = _square_counts(goal_points[:, :2], origin, n, half + EDGE_TOLERANCE) \
        - _square_counts(surface[:, :2], origin, n, half - EDGE_TOLERANCE)
    best = origin + GOAL_SEARCH_STEP * np.argwhere(score >= score.max())
    return best.mean(axis=0), 0.5 * (best.max(axis=0) - best.min(axis=0))


def _shape_distance(offsets: np.ndarray, kind: str, radius: float, half_height: float) -> np.ndarray:
    """Signed distance of points (n, 3), relative to the centre, to a sphere or an upright cylinder."""
    if kind == "ball":
        return np.linalg.norm(offsets, axis=1) - radius
    radial = np.linalg.norm(offsets[:, :2], axis=1) - radius
    axial = np.abs(offsets[:, 2]) - half_height
    outside = np.hypot(np.maximum(radial, 0.0), np.maximum(axial, 0.0))
    return np.minimum(np.maximum(radial, axial), 0.0) + outside


def _robust_fit(residuals, start: np.ndarray, scale: float, iterations: int = 30) -> np.ndarray:
    """Parameters minimising sum(soft_l1(residuals / scale)), by iteratively reweighted Gauss-Newton.

    The soft-L1 loss 2 (sqrt(1 + z^2) - 1) weighs a residual z by 1 / sqrt(1 + z^2): points far off
    the model (mis-segmented pixels, dropouts' neighbours) pull little. The Jacobian is taken by
    forward differences (a handful of parameters), with a little damping for the flat directions.
    """
    params = np.asarray(start, dtype=float).copy()
    step_size = 1e-6
    for _ in range(iterations):
        value = residuals(params)
        jacobian = np.stack([(residuals(params + step_size * e) - value) / step_size
                             for e in np.eye(len(params))], axis=1)
        weights = 1.0 / np.sqrt(1.0 + (value / scale) ** 2)
        normal = jacobian.T @ (weights[:, None] * jacobian)
        step = np.linalg.solve(normal + 1e-9 * np.trace(normal) * np.eye(len(params)),
                               -jacobian.T @ (weights * value))
        params += step
        if np.linalg.norm(step) < 1e-7:
            break
    return params


def estimate_object(depth: np.ndarray, object_mask: np.ndarray, camera: CameraModel,
                    description: TaskDescription) -> tuple[np.ndarray, int]:
    """The object's centre: its known shape fitted to its back-projected surface points (robust loss)."""
    spec = description.object
    cloud = camera.back_project_pixels(depth, object_mask & (depth > 0))
    if len(cloud) < MIN_OBJECT_PIXELS:
        raise PerceptionError(f"the {spec.kind} is not visible: {len(cloud)} pixels with a valid depth, at least "
                              f"{MIN_OBJECT_PIXELS} are needed")
    middle = np.median(cloud, axis=0)
    cloud = cloud[np.linalg.norm(cloud - middle, axis=1) < 3 * max(spec.radius, spec.half_height)]
    away = middle - camera.position
    start = middle + spec.radius * away / np.linalg.norm(away)  # the seen surface faces the camera
    centre = _robust_fit(lambda c: _shape_distance(cloud - c, spec.kind, spec.radius, spec.half_height), start,
                         scale=0.005)
    return centre, len(cloud)


def perceive(rgb: np.ndarray, depth: np.ndarray, camera: CameraModel, description: TaskDescription,
             segmenter: Segmenter | None = None) -> Estimates:
    """Estimate the goal centre and the object's centre from one RGB-D frame.

    :param rgb: (height, width, 3) uint8 image.
    :param depth: (height, width) depth along the optical axis in metres; 0 marks an invalid pixel.
    :param camera: the camera that took them.
    :param description: the task's public description (goal size and surface height, object shape).
    :param segmenter: finds the goal and object pixels; :class:`ColourSegmenter` by default.
    :raises PerceptionError: when too little of the goal or the object is visible.
    """
    rgb, depth = np.asarray(rgb), np.asarray(depth, dtype=np.float64)
    if rgb.shape != (camera.height, camera.width, 3) or rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be a ({camera.height}, {camera.width}, 3) uint8 image, got {rgb.shape} "
                         f"{rgb.dtype}")
    if depth.shape != (camera.height, camera.width):
        raise ValueError(f"depth must be a ({camera.height}, {camera.width}) image, got {depth.shape}")
    masks = (segmenter or ColourSegmenter()).segment(rgb, depth, description)
    goal, spread = estimate_goal(depth, masks.goal, camera, description)
    start, object_pixels = estimate_object(depth, masks.object, camera, description)
    return Estimates(goal=goal, object_start=start, goal_spread=spread,
                     goal_pixels=int(np.count_nonzero(masks.goal & (depth > 0))), object_pixels=object_pixels)
