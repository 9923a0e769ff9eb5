"""Value rules of each table kind, checked after a table's cells have been parsed."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .columns import magnitudes
from .geometry import find_self_intersection
from .nomenclature import COLUMNS
from .schema import (CLAIM_COMPARISONS, CLAIM_DIRECTIONS, CLAIM_FRICTION_MODELS,
                     DEFAULT_H0_SOURCE, EXPERIMENT_ID, FRICTION_MODELS, H0_SOURCES, KINDS,
                     Problem, echo, name_problem)
from .units import format_number as _n
from .units import format_unit


def check_table(frame: pd.DataFrame, kind: str, *, filename: str = "<table>",
                rows: tuple[int, ...] | None = None):
    """Check a parsed table's values against its kind's rules.

    Rules: releases — safe unique experiment ids, mass > 0, r0 > 0, h0 > 0 (if given),
    A > 0 (if given), slope in [0°, 90°), bulk density > 0, grain diameter > 0, a valid
    ``h0_source`` that has its value; perimeter — at least three distinct vertices, closed
    (an open ring is closed by repeating its first vertex: a note, not an error), not
    self-intersecting; profile — depth >= 0, no two pins at one (x, y); front — t strictly
    increasing; every ``*_uncertainty`` column >= 0; materials — positive sizes and
    densities, min <= mean <= max, uncertainties >= 0.

    Parameters
    ----------
    frame : pandas.DataFrame
    kind : str
    filename : str
    rows : tuple of int, optional
        File line number of each row (default: row i is line i + 3).

    Returns
    -------
    (pandas.DataFrame, list of Problem, list of str)
        The (possibly repaired) frame, the problems and the repair notes.
    """
    if rows is None:
        rows = tuple(range(3, 3 + len(frame)))
    problems: list[Problem] = []
    notes: list[str] = []

    def p(i, col, msg):
        problems.append(Problem(filename, rows[i] if i is not None else None, col, msg))

    def mags(col, unit):
        if col not in frame.columns:
            return np.full(len(frame), np.nan)
        return magnitudes(frame[col], unit)

    def texts(col):
        return list(frame[col]) if col in frame.columns else []

    def positive(col, unit, strict=True):
        if col not in frame.columns:
            return
        for i, v in enumerate(mags(col, unit)):
            if math.isnan(v):  # missing (allowed, or already reported by the parser)
                continue
            if (v <= 0 if strict else v < 0):
                p(i, col, f"must be {'> 0' if strict else '>= 0'}, got {_n(v)} {unit}")

    for col in KINDS[kind].uncertainty_columns:
        positive(col, COLUMNS[col].unit, strict=False)

    if kind == "releases":
        seen: dict[str, int] = {}
        for i, eid in enumerate(texts("experiment_id")):
            why = name_problem(eid, EXPERIMENT_ID, "experiment id")
            if why is not None:
                p(i, "experiment_id", why)
            key = eid.casefold()
            if key in seen:
                p(i, "experiment_id",
                  f"duplicate experiment id {echo(eid)} (also row {rows[seen[key]]})")
            else:
                seen[key] = i
        for i, mat in enumerate(texts("material")):
            if not mat.strip():
                p(i, "material", "empty material")
        positive("mass", "kg")
        positive("r0", "m")
        positive("h0", "m")
        positive("aspect_ratio", "dimensionless")
        positive("bulk_density", "kg/m**3")
        positive("grain_diameter", "m")
        for i, s in enumerate(mags("slope", "degree")):
            if not (0.0 <= s < 90.0):
                p(i, "slope", f"slope must be in [0, 90) degrees, got {_n(s)} degree")
        if "h0_source" in frame.columns:
            for i, src in enumerate(frame["h0_source"]):
                if src == "":
                    continue
                if src not in H0_SOURCES:
                    p(i, "h0_source",
                      f"unknown h0_source {echo(src)} (one of {', '.join(H0_SOURCES)})")
                elif src == "measured" and ("h0" not in frame or math.isnan(mags("h0", "m")[i])):
                    p(i, "h0_source", "h0_source is 'measured' but h0 is missing")
                elif src == "stated_aspect_ratio" and (
                        "aspect_ratio" not in frame
                        or math.isnan(mags("aspect_ratio", "dimensionless")[i])):
                    p(i, "h0_source", "h0_source is 'stated_aspect_ratio' but aspect_ratio is missing")
        frame = frame.copy()
        sources = texts("h0_source") or [""] * len(frame)
        h0_source = [s if s else DEFAULT_H0_SOURCE for s in sources]
        if "h0_source" in frame.columns:
            frame["h0_source"] = h0_source
        else:  # keep the canonical column order
            pos = [c for c in KINDS["releases"].columns if c in frame.columns or c == "h0_source"]
            frame.insert(pos.index("h0_source"), "h0_source", h0_source)
    elif kind == "perimeter" and {"x", "y"} <= set(frame.columns):
        frame, rows = _check_perimeter(frame, rows, filename, p, notes)
    elif kind == "profile":
        positive("depth", "m", strict=False)
        if {"x", "y"} <= set(frame.columns):
            first: dict[tuple[float, float], int] = {}
            for i, xy in enumerate(zip(mags("x", "m"), mags("y", "m"))):
                if math.isnan(xy[0]) or math.isnan(xy[1]):
                    continue
                if xy in first:
                    p(i, None, f"duplicate pin: same (x, y) as row {rows[first[xy]]} (one depth "
                               "per pin)")
                else:
                    first[xy] = i
    elif kind == "front":
        t = mags("t", "s")
        for i in range(1, len(t)):
            if math.isnan(t[i]) or math.isnan(t[i - 1]):
                continue
            if not t[i] > t[i - 1]:
                p(i, "t", f"times must be strictly increasing ({_n(t[i])} s after "
                          f"{_n(t[i - 1])} s in row {rows[i - 1]})")
    elif kind == "materials":
        for c, u in (("grain_diameter", "m"), ("grain_density", "kg/m**3")):
            positive(c, u)
        for c in ("grain_diameter_min", "grain_diameter_max"):
            positive(c, "m")
        for c in ("repose_angle_uncertainty", "bed_friction_angle_uncertainty"):
            positive(c, "degree", strict=False)
        d, lo, hi = mags("grain_diameter", "m"), mags("grain_diameter_min", "m"), \
            mags("grain_diameter_max", "m")
        for i in range(len(frame)):
            if not math.isnan(lo[i]) and lo[i] > d[i]:
                p(i, "grain_diameter_min", "range minimum above the mean diameter")
            if not math.isnan(hi[i]) and hi[i] < d[i]:
                p(i, "grain_diameter_max", "range maximum below the mean diameter")
    elif kind == "claims":
        vocab = {"comparison": CLAIM_COMPARISONS, "direction": CLAIM_DIRECTIONS,
                 "friction_model": CLAIM_FRICTION_MODELS}
        for col, allowed in vocab.items():
            for i, v in enumerate(texts(col)):
                if v not in allowed:
                    p(i, col, f"unknown value {echo(v)} (one of {', '.join(allowed)})")
        seen_ids: dict[str, int] = {}
        for i, cid in enumerate(texts("claim_id")):
            if cid in seen_ids:
                p(i, "claim_id", f"duplicate claim id {echo(cid)}")
            seen_ids[cid] = i
    elif kind in ("friction_sets", "best_fits"):
        for i, fm in enumerate(texts("friction_model")):
            if fm not in FRICTION_MODELS:
                p(i, "friction_model",
                  f"unknown friction model {echo(fm)} (one of {FRICTION_MODELS})")
    return frame, problems, notes


def _check_perimeter(frame, rows, filename, p, notes):
    """At least three distinct vertices, closed (closing an open ring), not self-intersecting."""
    x = magnitudes(frame["x"], frame["x"].pint.units)
    y = magnitudes(frame["y"], frame["x"].pint.units)
    distinct = {(a, b) for a, b in zip(x, y)}
    if np.isnan(x).any() or np.isnan(y).any():
        return frame, rows  # bad cells already reported; the geometry cannot be checked
    if len(distinct) < 3:
        p(None, None, f"a perimeter needs at least 3 distinct vertices, found {len(distinct)}")
        return frame, rows
    appended = x[0] != x[-1] or y[0] != y[-1]
    if appended:
        frame = pd.concat([frame, frame.iloc[[0]]], ignore_index=True)
        rows = rows + (rows[-1] + 1,)
        x = np.append(x, x[0])
        y = np.append(y, y[0])
        notes.append(f"{filename}: perimeter was open; closed it by repeating the first "
                     f"vertex (row {rows[0]}) at the end")

    crossing = find_self_intersection(x, y)
    if crossing is not None:
        def row(k):  # the vertex appended to close an open ring is the first row's
            return rows[0] if appended and k == len(rows) - 1 else rows[k]

        px, py = crossing.point
        where = f"at ({_n(px)}, {_n(py)}) {format_unit(frame['x'].pint.units)}"
        if crossing.edges is None:
            p(None, None, f"perimeter is self-intersecting {where}")
        else:
            (a0, a1), (b0, b1) = crossing.edges
            p(a0, None, f"perimeter is self-intersecting {where}: edge from row {row(a0)} "
                        f"to row {row(a1)} meets edge from row {row(b0)} to row {row(b1)}")
    return frame, rows


__all__ = ["check_table"]
