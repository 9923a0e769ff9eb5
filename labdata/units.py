"""The project's single pint unit registry.

Every module that needs units imports :data:`ureg` (or :data:`Q_`) from here; nothing
else in slumplab creates a :class:`pint.UnitRegistry`.  The registry is installed as
pint's application registry and as pint-pandas' registry, so quantities built by pandas
columns, by the CLI and by the lab-data readers are all compatible.
"""

from __future__ import annotations

import pint
import pint_pandas

ureg = pint.UnitRegistry()
pint.set_application_registry(ureg)
pint_pandas.PintType.ureg = ureg
Q_ = ureg.Quantity

__all__ = ["ureg", "Q_"]


# --- safe parsing and canonical formatting (added for the lab-data store) -----------------

import math as _math
import re as _re

_UNIT_CHARS = _re.compile(r"^[A-Za-z0-9_ .*/^()µμ%°-]*$")
_CHAINED_POWER = _re.compile(r"(\*\*|\^)\s*[-+(]*\s*[\d.]+\s*\)?\s*(\*\*|\^)")
_LONG_DIGITS = _re.compile(r"\d{3,}")
_NUMBER = _re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_MAX_UNIT_LEN = 64


def parse_unit(text: str) -> pint.Unit:
    """Parse a unit string from untrusted input.

    Only a plain unit expression is accepted (letters, digits, ``* / ^ ( ) . -``, ``µ``,
    ``%``, ``°``; at most 64 characters; exponents of at most two digits and no chained
    powers), so a hostile string cannot make the parser compute a huge number.  Nothing is
    evaluated by Python.

    Parameters
    ----------
    text : str
        e.g. ``"cm"``, ``"g / cm^3"``, ``"degree"``, ``"dimensionless"``.

    Returns
    -------
    pint.Unit

    Raises
    ------
    ValueError
        With a one-line reason when the string is empty, not a unit or not allowed.
    """
    s = text.strip()
    if not s:
        raise ValueError("no unit given")
    if len(s) > _MAX_UNIT_LEN:
        raise ValueError(f"unit string longer than {_MAX_UNIT_LEN} characters")
    if not _UNIT_CHARS.match(s) or _CHAINED_POWER.search(s) or _LONG_DIGITS.search(s):
        raise ValueError(f"not a plain unit expression: {s!r}")
    try:
        unit = ureg.parse_units(s)
    except Exception as exc:  # pint raises several types (UndefinedUnitError, ValueError...)
        reason = str(exc).strip() or type(exc).__name__
        raise ValueError(f"not a unit: {s!r} ({reason})") from None
    return unit


def parse_quantity(text: str) -> pint.Quantity:
    """Parse ``"<number> <unit>"`` (e.g. ``"0.5 kg"``, ``"5 deg"``) from untrusted input.

    The number is read with :func:`float` after a strict pattern match (no ``nan``, ``inf``,
    underscores or expressions); the unit with :func:`parse_unit`.  A bare number is refused:
    use ``"0.86 dimensionless"`` for a ratio.

    Parameters
    ----------
    text : str

    Returns
    -------
    pint.Quantity
        Magnitude as float64.

    Raises
    ------
    ValueError
    """
    if not isinstance(text, str):
        raise ValueError(f"expected a string such as '0.5 kg', got {type(text).__name__}")
    m = _NUMBER.match(text)
    if not m:
        raise ValueError(f"not '<number> <unit>': {text!r}")
    value = float(m.group(1))
    if not _math.isfinite(value):
        raise ValueError(f"not a finite number: {text!r}")
    if not m.group(2):
        raise ValueError(f"no unit in {text!r} (write e.g. '{m.group(1)} cm')")
    return Q_(value, parse_unit(m.group(2)))


def format_unit(unit) -> str:
    """The canonical text of a unit, as written in a table's unit row.

    Long unit names (``"gram / centimeter ** 3"``) and ``"dimensionless"`` for a pure
    number; :func:`parse_unit` reads every such string back to an equal unit.

    Parameters
    ----------
    unit : pint.Unit or str

    Returns
    -------
    str
    """
    u = ureg.Unit(unit) if isinstance(unit, str) else unit
    text = str(u)
    return text if text else "dimensionless"


__all__ += ["parse_unit", "parse_quantity", "format_unit"]
