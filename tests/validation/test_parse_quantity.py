"""The one wrapper of parse_quantity for validation and reports: kinds and messages."""

from __future__ import annotations

import math

import pytest

from slumplab.labdata.units import ureg
from slumplab.validation.scenes import SceneInputError
from slumplab.validation.units import (UnitInputError, has_dimension, parse_angle,
                                       parse_length, parse_quantity_of, parse_time,
                                       parse_tolerance_value, parse_uncertainty_value)


@pytest.mark.parametrize("text, unit", [
    ("5 mm", "m"), ("2 min", "s"), ("0.5 kg", "kg"), ("10 deg", "rad"), ("1 rad", "rad"),
    ("30 arcmin", "rad"), ("16 GiB", "B"), ("100 MB", "B"), ("1.4 g/cm^3", "kg/m^3"),
])
def test_quantities_of_the_right_kind_are_accepted(text, unit):
    assert has_dimension(parse_quantity_of(text, unit), unit)


@pytest.mark.parametrize("text, unit, words", [
    ("5 kg", "m", "'5 kg' is not a length (write e.g. '5 mm')"),
    ("5 GiB", "rad", "'5 GiB' is not an angle"),         # dimensionless in pint, not an angle
    ("10 percent", "rad", "'10 percent' is not an angle"),
    ("0.5 dimensionless", "rad", "is not an angle"),
    ("10 deg", "B", "'10 deg' is not an amount of memory"),
    ("3 s", "kg/m^3", "is not a density"),
])
def test_quantities_of_another_kind_are_refused(text, unit, words):
    with pytest.raises(UnitInputError) as err:
        parse_quantity_of(text, unit)
    assert words in str(err.value)


def test_message_names_the_option_and_raises_the_callers_error():
    with pytest.raises(SceneInputError, match=r"^--edge: '5kg' is not a length \(write e\.g\. '1 mm'\)$"):
        parse_quantity_of("5kg", "m", example="1 mm", name="--edge", error=SceneInputError)
    with pytest.raises(UnitInputError, match=r"^--dx: no unit in '5'"):
        parse_quantity_of("5", "m", name="--dx")


def test_a_quantity_object_is_checked_not_parsed():
    q = ureg.Quantity(3.0, "cm")
    assert parse_quantity_of(q, "m") is q
    with pytest.raises(UnitInputError, match="is not an angle"):
        parse_quantity_of(q, "rad")


def test_the_parsers_built_on_it_convert_to_si():
    assert parse_length("5 mm") == pytest.approx(5e-3)
    assert parse_time("2 min") == pytest.approx(120.0)
    assert parse_angle("90 deg") == pytest.approx(math.pi / 2)
    assert parse_tolerance_value("3 cm", "length") == pytest.approx(0.03)
    assert parse_tolerance_value(0.1, None) == 0.1
    assert parse_uncertainty_value("0.5 deg", "angle") == pytest.approx(math.radians(0.5))
    assert parse_uncertainty_value("1 g/cm^3", "density") == pytest.approx(1000.0)
    with pytest.raises(UnitInputError, match="must be positive"):
        parse_length("-5 mm")
    with pytest.raises(UnitInputError, match="is not an angle"):
        parse_uncertainty_value("1 percent", "angle")
    with pytest.raises(UnitInputError, match="is not a time"):
        parse_tolerance_value("1 m", "time")
