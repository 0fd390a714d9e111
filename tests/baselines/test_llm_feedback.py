"""The LLM's per-trial feedback (docs/algorithms.md section 6) on hand-made outcomes, measured along s0 -> g."""
import math

import numpy as np
import pytest

from baselines.llm.prompt import MissReport, miss_report

HALF_SIZE = 0.05
SOUTH = (np.zeros(2), np.array([0.0, -1.0]))  # start at the origin, goal 1 m towards -y


@pytest.mark.parametrize("outcome, text", [
    # Looking from s0 = (0, 0) towards g = (0, -1), i.e. facing -y, the left hand points to +x.
    ((0.10, -0.80), "LEFT by 0.100 m, FELL SHORT by 0.200 m"),
    ((-0.03, -1.30), "RIGHT by 0.030 m, OVERSHOT by 0.300 m"),
    ((0.00, -0.70), "FELL SHORT by 0.300 m"),  # on the line: no side is named
    ((0.20, -1.00), "LEFT by 0.200 m"),  # level with the goal: neither short nor over
    ((0.02, -1.01), "GOAL"),
    ((-0.049, -0.951), "GOAL"),  # near the square's corner
    ((0.00, 0.40), "WRONG HALF, FELL SHORT by 1.400 m"),  # behind the start
    ((-0.50, 0.10), "WRONG HALF, RIGHT by 0.500 m, FELL SHORT by 1.100 m"),
])
def test_labels_relative_to_start_goal_line(outcome, text):
    assert miss_report(*SOUTH, np.array(outcome), HALF_SIZE).text() == text


def test_components_are_signed_projections():
    report = miss_report(*SOUTH, np.array([0.1, -0.8]), HALF_SIZE)
    assert report == MissReport(along_track_m=pytest.approx(-0.2), cross_track_m=pytest.approx(0.1),
                                wrong_half=False, in_goal=False)


def test_direction_follows_the_goal_not_the_axes():
    # Start (1, 1), goal (-1, 1): facing -x, the left hand points to -y.
    start, goal = np.array([1.0, 1.0]), np.array([-1.0, 1.0])
    assert miss_report(start, goal, np.array([-1.0, 0.5]), HALF_SIZE).text() == "LEFT by 0.500 m"
    assert miss_report(start, goal, np.array([-1.3, 1.2]), HALF_SIZE).text() == "RIGHT by 0.200 m, OVERSHOT by 0.300 m"
    # A diagonal: 45 degrees into the third quadrant; 0.1 m beyond the goal and 0.1 m to its left.
    goal = np.array([-0.5, -0.5])
    along, left = goal / np.linalg.norm(goal), np.array([0.5, -0.5]) / math.sqrt(0.5)
    report = miss_report(np.zeros(2), goal, goal + 0.1 * along + 0.1 * left, HALF_SIZE)
    assert (report.along_track_m, report.cross_track_m) == (pytest.approx(0.1), pytest.approx(0.1))
    assert report.text() == "LEFT by 0.100 m, OVERSHOT by 0.100 m"


def test_ricochet_outcome_on_the_pendulum_side_is_wrong_half():
    # Ricochet's goals lie at x >= 0; a pendulum alone sends the ball into the third quadrant.
    report = miss_report(np.zeros(2), np.array([0.35, -0.16]), np.array([-0.3, -0.3]), HALF_SIZE)
    assert report.wrong_half and report.text().startswith("WRONG HALF, ")


def test_goal_square_edges():
    goal = np.array([0.0, -1.0])
    assert miss_report(np.zeros(2), goal, goal + [0.0499, -0.0499], HALF_SIZE).in_goal
    assert not miss_report(np.zeros(2), goal, goal + [0.0501, 0.0], HALF_SIZE).in_goal
    assert not miss_report(np.zeros(2), goal, goal + [0.04, 0.06], HALF_SIZE).in_goal


def test_uses_only_xy_of_the_start():
    assert miss_report(np.array([0.0, 0.0, 0.33]), np.array([0.0, -1.0]), np.array([0.1, -0.8]),
                       HALF_SIZE).text() == "LEFT by 0.100 m, FELL SHORT by 0.200 m"


def test_start_at_goal_has_no_direction():
    with pytest.raises(ValueError, match="no direction"):
        miss_report(np.zeros(2), np.zeros(2), np.ones(2), HALF_SIZE)
