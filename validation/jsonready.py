"""Plain JSON values from results: the one conversion every JSON output of slumplab uses.

JSON has no NaN or infinity and the :mod:`json` module knows no numpy types, while results
hold numpy scalars and arrays and NaN for "no value".  :func:`json_ready` turns them into
what ``json.dumps(..., allow_nan=False)`` writes: numbers, None for a missing value.
"""

from __future__ import annotations

import json
import math

import numpy as np


def json_ready(obj):
    """A copy of ``obj`` that :func:`json.dumps` writes as standard JSON.

    Dicts (keys as strings), lists and tuples (as lists) are copied element by element;
    numpy scalars become Python numbers and bools, numpy arrays nested lists; a float that
    is NaN or infinite becomes None.  Anything else is returned as it is.
    """
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


_SCALARS = (str, int, float, bool, type(None), np.generic)
_PLAIN = frozenset((str, int, float, bool, type(None)))
_STR = frozenset((str,))


def _encoder():
    """One-line encoder of plain JSON values that refuses NaN and infinities (ValueError) and
    anything :mod:`json` cannot write (TypeError); the C encoder where there is one, built
    once (``json.JSONEncoder.encode`` builds it again at every call)."""
    from json import encoder as enc

    def refuse(o):
        raise TypeError(f"{type(o).__name__} is not plain JSON")

    if getattr(enc, "c_make_encoder", None) is not None:
        c = enc.c_make_encoder(None, refuse, enc.encode_basestring_ascii, None, ": ", ", ",
                               False, False, False)
        return lambda o: "".join(c(o, 0))
    return json.JSONEncoder(allow_nan=False, default=refuse).encode


_ENCODE = _encoder()


def _flat_record(obj) -> bool:
    if not isinstance(obj, dict) or not set(map(type, obj)) <= _STR:
        return False
    return (set(map(type, obj.values())) <= _PLAIN
            or all(isinstance(v, _SCALARS) for v in obj.values()))


def _record_line(row: dict) -> str:
    try:
        return _ENCODE(row)                     # plain values: the encoder alone
    except (TypeError, ValueError):             # numpy scalars, NaN, infinities
        return _ENCODE(json_ready(row))


def json_chunks(obj, indent: int = 1):
    """The text of :func:`json_text`, piece by piece (to write a large result to a file
    without holding its whole text)."""
    nl = "\n"

    def walk(o, depth: int):
        pad, inner = " " * (indent * depth), " " * (indent * (depth + 1))
        if isinstance(o, np.ndarray):
            o = o.tolist()
        if isinstance(o, dict):
            if not o:
                yield "{}"
                return
            yield "{"
            for i, (k, v) in enumerate(o.items()):
                yield ("," if i else "") + nl + inner + _ENCODE(str(k)) + ": "
                yield from walk(v, depth + 1)
            yield nl + pad + "}"
        elif isinstance(o, (list, tuple)):
            if not o:
                yield "[]"
                return
            yield "["
            if all(map(_flat_record, o)):
                sep = "," + nl + inner
                for i, v in enumerate(o):
                    yield (sep if i else nl + inner) + _record_line(v)
            else:
                for i, v in enumerate(o):
                    yield ("," if i else "") + nl + inner
                    yield from walk(v, depth + 1)
            yield nl + pad + "]"
        else:
            yield _ENCODE(json_ready(o))

    yield from walk(obj, 0)


def json_text(obj, indent: int = 1) -> str:
    """``json.dumps(json_ready(obj), indent=indent)``, with a list of flat records on one
    line per record.

    A list whose items are all flat records (dicts of strings to numbers, strings, bools
    or None) is written one record a line, in the compact form; the rest is indented as
    :func:`json.dumps` indents it.  The values are :func:`json_ready`'s, so
    :func:`json.loads` of the text gives ``json_ready(obj)``.  Why: ``indent`` makes
    :mod:`json` encode in Python, value by value, and a table of a million residuals (a
    calibration of a large perimeter and front series) then spends most of its time being
    written.
    """
    return "".join(json_chunks(obj, indent))


__all__ = ["json_ready", "json_text", "json_chunks"]
