"""Input checks shared by the solver's records (Scene, the friction laws, the releases).

A scene is built from plain SI floats only: a pint quantity, a string, a bool, a numpy
array, NaN or an infinity in a numeric field is refused with a message naming the field,
and so is a float such as 3.9 where an integer is required (never truncated).  Messages
print numbers as plain decimals.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import fields


def show(value) -> str:
    """A value as a message prints it: numbers as plain decimals (never ``np.float64(...)``)."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return repr(int(value)) if isinstance(value, numbers.Integral) else repr(float(value))
    if isinstance(value, (tuple, list)):
        return "(" + ", ".join(show(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def kind_of(value) -> str:
    """The type of a refused value, in words."""
    if isinstance(value, bool):
        return "a bool"
    mod = type(value).__module__.split(".")[0]
    if mod == "pint":
        return "a quantity with units (convert it to an SI float first)"
    if mod == "numpy" and hasattr(value, "shape") and getattr(value, "ndim", 0) > 0:
        return "a numpy array"
    return f"a {type(value).__name__}"


def real(name: str, value, problems: list, *, lo=None, hi=None, lo_open=False,
         hi_open=False, what: str = "") -> float | None:
    """Check that ``value`` is a plain, finite real number within bounds.

    Bools, strings, pint quantities, arrays, NaN and infinities are refused.  A problem
    naming the field is appended to ``problems``; the value is returned as a float (None
    when refused).

    Parameters
    ----------
    name : str
        The field, as the message names it.
    value : object
    problems : list of str
    lo, hi : float, optional
        Bounds; ``lo_open`` / ``hi_open`` exclude them.
    what : str
        What the number is, with its unit (e.g. "a length [m]").
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        problems.append(f"{name} must be a plain number{' (' + what + ')' if what else ''}, "
                        f"got {kind_of(value)}: {show(value)}")
        return None
    v = float(value)
    if not math.isfinite(v):
        problems.append(f"{name} must be finite, got {show(v)}")
        return None
    bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
    bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
    if bad_lo or bad_hi:
        if lo is not None and hi is not None:
            cond = (f"lie in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}")
        elif lo is not None:
            cond = f"be {'>' if lo_open else '>='} {lo:g}"
        else:
            cond = f"be {'<' if hi_open else '<='} {hi:g}"
        problems.append(f"{name} must {cond}{' (' + what + ')' if what else ''}, got {show(v)}")
        return None
    return v


def integer(name: str, value, problems: list, *, lo: int | None = None) -> int | None:
    """Check that ``value`` is an integer (not a bool, not a float such as 3.9) >= ``lo``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        problems.append(f"{name} must be an integer, got {kind_of(value)}: {show(value)}")
        return None
    if lo is not None and value < lo:
        problems.append(f"{name} must be an integer >= {lo}, got {show(value)}")
        return None
    return int(value)


def check_annotated(obj, problems: list, skip=()) -> None:
    """Type-check the ``float``, ``int`` and ``bool`` fields of a dataclass, normalising them.

    Fields annotated ``float`` must be plain finite reals (stored as float), ``int`` plain
    integers, ``bool`` bools; ``X | None`` also admits None.  Other fields are left to the
    caller.
    """
    cls = type(obj).__name__
    for f in fields(obj):
        if f.name in skip:
            continue
        ann = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        base, optional = ann, False
        if ann.endswith("| None"):
            base, optional = ann[: -len("| None")].strip(), True
        value = getattr(obj, f.name)
        if optional and value is None:
            continue
        name = f"{cls}.{f.name}" if cls != "Scene" else f.name
        if base == "float":
            v = real(name, value, problems)
        elif base == "int":
            v = integer(name, value, problems)
        elif base == "bool":
            if type(value).__name__ not in ("bool", "bool_"):
                problems.append(f"{name} must be True or False, got {kind_of(value)}: "
                                f"{show(value)}")
                v = None
            else:
                v = bool(value)
        else:
            continue
        if v is not None and type(v) is not type(value):
            object.__setattr__(obj, f.name, v)


def raise_problems(what: str, problems: list) -> None:
    if problems:
        raise ValueError(f"invalid {what}: " + "; ".join(problems))


