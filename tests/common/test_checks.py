"""The config checks of the common layer: each rule, the field and value it names, ints and None."""
import dataclasses

import pytest

from phyplan_agents.common.checks import ConfigValueError, check_choices, check_numbers


@dataclasses.dataclass
class Settings:
    """One field per kind of rule."""

    steps: int = 3
    rate: float = 0.1
    floor: float = -1.0
    temperature: float = 1.0
    cap: int | None = None
    mode: str = "a"


def check(settings: Settings) -> None:
    check_numbers(settings, positive=("steps", "rate", "cap"), finite=("floor",), below={"floor": 1.0},
                  within={"temperature": (0.0, 2.0)})
    check_choices(settings, {"mode": ("a", "b")})


def test_good_values_pass():
    check(Settings())
    check(Settings(steps=1, rate=1, cap=4, floor=0.5, temperature=2.0, mode="b"))  # an int is a number


@pytest.mark.parametrize("change, message", [
    (dict(steps=0), "Settings.steps must be a positive integer, got 0"),
    (dict(steps=2.0), "Settings.steps must be a positive integer, got 2.0"),
    (dict(steps=True), "Settings.steps must be a positive integer, got True"),
    (dict(rate=float("nan")), "Settings.rate must be a positive number, got nan"),
    (dict(cap=0), "Settings.cap must be a positive integer or None, got 0"),
    (dict(floor=1.0), "Settings.floor must be a finite number below 1, got 1.0"),
    (dict(floor=float("-inf")), "Settings.floor must be a finite number below 1, got -inf"),
    (dict(temperature=2.5), r"Settings.temperature must be a number in \[0, 2\], got 2.5"),
    (dict(mode="c"), r"Settings.mode must be one of \('a', 'b'\), got 'c'"),
])
def test_a_bad_value_is_named_with_its_rule(change, message):
    with pytest.raises(ConfigValueError, match=message) as error:
        check(Settings(**change))
    assert error.value.field == next(iter(change))
    assert isinstance(error.value, ValueError)


def test_non_negative_allows_zero():
    check_numbers(Settings(steps=0), non_negative=("steps",))
    with pytest.raises(ValueError, match="Settings.steps must be a non-negative integer, got -1"):
        check_numbers(Settings(steps=-1), non_negative=("steps",))
