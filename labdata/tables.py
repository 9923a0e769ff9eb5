"""Unit-aware tables: CSV with a two-row header (names, then units) <-> pint-pandas frames.

File format
-----------
Row 1 holds canonical column names (:mod:`labdata.nomenclature`), row 2 their units
(``"cm"``, ``"g / cm ** 3"``, ``"degree"``, ``"dimensionless"``; empty for text columns),
every further row one record.  A missing number is an empty cell (only in columns that
allow it); ``nan``/``inf`` are refused.  Files are UTF-8, comma separated, minimal quoting.

Numbers are read as float64 *before* they are wrapped as pint-pandas columns: pint-pandas
keeps an integer subtype and a later unit conversion then truncates (DESIGN §5).  Floats are
written with :func:`repr`, so ``write_table`` then ``read_table`` gives back bit-identical
magnitudes and equal units, and a file written by ``write_table`` is reproduced byte for byte.

Table kinds
-----------
``materials`` (Table I), ``releases`` (one row per experiment), ``perimeter`` (closed
polygon x, y), ``profile`` (x, y, depth at each pin), ``front`` (t, front_position),
``friction_sets`` (Table II), ``claims`` (stated model-vs-lab comparisons) and
``best_fits`` (best-fit parameters per slope).
"""

from __future__ import annotations

import csv
import io
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pint_pandas

from .nomenclature import COLUMNS, TEXT, canonical_name
from .units import format_unit, parse_unit

#: Default size limit for one input file [bytes].
DEFAULT_MAX_BYTES = 20 * 1024 * 1024

#: Experiment identifiers: safe as a folder name on every common filesystem.
EXPERIMENT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")

#: Which initial height a simulation uses (see :func:`labdata.checks.model_h0`).
H0_SOURCES = ("measured", "stated_aspect_ratio", "mass_volume")
DEFAULT_H0_SOURCE = "mass_volume"

FRICTION_MODELS = ("coulomb", "mu_i")

#: Vocabulary of the claims table.
CLAIM_COMPARISONS = ("model_vs_lab", "model_sensitivity")
CLAIM_DIRECTIONS = ("over", "under", "within", "agree", "disagree", "best_fit")
CLAIM_FRICTION_MODELS = ("coulomb", "mu_i", "both", "unspecified", "best_fit")

_NUM = re.compile(r"^\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*$")
_NAN_WORDS = {"nan", "na", "n/a", "null", "none", "-nan", "+nan"}
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: where it is and what is wrong.

    Attributes
    ----------
    file : str
        File name (as given, or relative to the ingested folder).
    row : int or None
        1-based line number in the file (row 1 = names, row 2 = units); None if file-wide.
    column : str or None
        Column name (or TOML key); None if the whole row or file is concerned.
    message : str
    """

    file: str
    row: int | None
    column: str | None
    message: str

    def __str__(self) -> str:
        where = self.file
        if self.row is not None:
            where += f", row {self.row}"
        if self.column is not None:
            where += f", column '{self.column}'"
        return f"{where}: {self.message}"


class TableError(ValueError):
    """A table could not be read; ``problems`` lists everything found."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


@dataclass(frozen=True)
class TableKind:
    """Schema of one table kind.

    Attributes
    ----------
    name : str
    required : tuple of str
        Columns every file must have.
    optional : tuple of str
        Columns a file may have.
    nullable : frozenset of str
        Columns whose cells may be empty (a missing value).
    description : str
    """

    name: str
    required: tuple[str, ...]
    optional: tuple[str, ...] = ()
    nullable: frozenset[str] = field(default_factory=frozenset)
    description: str = ""

    @property
    def columns(self) -> tuple[str, ...]:
        """All allowed columns in their canonical order."""
        return self.required + self.optional


_CLAIM_NUMERIC = ("slope_min", "slope_max", "mass_min", "mass_max", "grain_diameter", "low", "high")

KINDS: dict[str, TableKind] = {
    k.name: k
    for k in [
        TableKind(
            "materials",
            ("material", "material_name", "grain_diameter", "grain_diameter_min",
             "grain_diameter_max", "grain_density", "repose_angle", "repose_angle_uncertainty",
             "bed_friction_angle", "bed_friction_angle_uncertainty"),
            ("source", "notes"),
            frozenset({"grain_diameter_min", "grain_diameter_max", "grain_density",
                       "repose_angle", "repose_angle_uncertainty", "bed_friction_angle",
                       "bed_friction_angle_uncertainty"}),
            "material properties (Maeno et al. 2013, Table I)",
        ),
        TableKind(
            "releases",
            ("experiment_id", "material", "grain_diameter", "mass", "r0", "slope",
             "bulk_density"),
            ("h0", "aspect_ratio", "h0_source", "source", "notes"),
            frozenset({"h0", "aspect_ratio"}),
            "release conditions, one row per experiment",
        ),
        TableKind("perimeter", ("x", "y"), description="deposit perimeter, a closed polygon"),
        TableKind("profile", ("x", "y", "depth"), description="pin depths of the deposit"),
        TableKind("front", ("t", "front_position"), description="front position along y = 0"),
        TableKind(
            "friction_sets",
            ("set_id", "friction_model"),
            ("delta", "delta_s", "delta_2", "i0", "source", "notes"),
            frozenset({"delta", "delta_s", "delta_2", "i0"}),
            "friction parameter sets (Table II)",
        ),
        TableKind(
            "claims",
            ("claim_id", "section", "figure", "comparison", "slope_min", "slope_max", "mass_min",
             "mass_max", "grain_diameter", "friction_model", "parameters", "metric",
             "direction", "qualifier", "low", "high", "scope", "quote"),
            ("notes",),
            frozenset(_CLAIM_NUMERIC),
            "the source's own stated comparisons of model and laboratory",
        ),
        TableKind(
            "best_fits",
            ("slope", "mass", "friction_model", "delta", "delta_s", "delta_2", "i0", "figure",
             "quote"),
            ("grain_diameter", "notes"),
            frozenset({"delta", "delta_s", "delta_2", "i0", "grain_diameter"}),
            "best-fit friction parameters per slope",
        ),
    ]
}

#: The measurement table kinds a store holds per experiment.
MEASUREMENT_KINDS = ("perimeter", "profile", "front")


# --------------------------------------------------------------------------- column helpers

def quantity_series(values, unit, name: str | None = None) -> pd.Series:
    """A pint-pandas Series of float64 magnitudes.

    Parameters
    ----------
    values : array_like of float
        Magnitudes (cast to float64 first, so no integer subtype is ever kept).
    unit : str or pint.Unit
    name : str, optional

    Returns
    -------
    pandas.Series
        dtype ``pint[unit]``.
    """
    arr = np.asarray(values, dtype=np.float64)
    u = parse_unit(unit) if isinstance(unit, str) else unit
    return pd.Series(pint_pandas.PintArray(arr, dtype=pint_pandas.PintType(u)), name=name)


def magnitudes(series: pd.Series, unit=None) -> np.ndarray:
    """Float64 magnitudes of a pint-pandas Series (NaN for missing), optionally converted.

    Parameters
    ----------
    series : pandas.Series
        A pint-pandas column.
    unit : str or pint.Unit, optional
        Convert to this unit first.

    Returns
    -------
    numpy.ndarray of float64
    """
    s = series.pint.to(unit) if unit is not None else series
    return s.pint.magnitude.to_numpy(dtype=np.float64, na_value=np.nan)


def column_unit(series: pd.Series):
    """The pint unit of a pint-pandas Series."""
    return series.pint.units


def _is_pint(series: pd.Series) -> bool:
    return isinstance(series.dtype, pint_pandas.PintType)


# --------------------------------------------------------------------------- decoding

def decode_bytes(data: bytes, filename: str, problems: list[Problem]) -> str | None:
    """Decode untrusted bytes as UTF-8 text, refusing binary content.

    Parameters
    ----------
    data : bytes
    filename : str
        For the problem records.
    problems : list of Problem
        Appended to.

    Returns
    -------
    str or None
        None when the bytes are not text.
    """
    if b"\x00" in data:
        line = data[: data.index(b"\x00")].count(b"\n") + 1
        problems.append(Problem(filename, line, None, "binary content (NUL byte): not a text file"))
        return None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        problems.append(Problem(filename, line, None,
                                f"not UTF-8 text (undecodable byte at offset {exc.start})"))
        return None
    m = _CONTROL.search(text)
    if m:
        line = text[: m.start()].count("\n") + 1
        problems.append(Problem(filename, line, None,
                                f"binary content (control character {ord(m.group()):#04x})"))
        return None
    return text


def read_limited(path: Path, max_bytes: int, filename: str, problems: list[Problem]) -> bytes | None:
    """Read a file of at most ``max_bytes`` bytes; record a problem if it is larger.

    Parameters
    ----------
    path : pathlib.Path
    max_bytes : int
        Size limit [bytes].
    filename : str
    problems : list of Problem

    Returns
    -------
    bytes or None
    """
    try:
        if not path.is_file():
            problems.append(Problem(filename, None, None, "not a regular file"))
            return None
        size = path.stat().st_size
        if size > max_bytes:
            problems.append(Problem(filename, None, None,
                                    f"file is {size} bytes, over the limit of {max_bytes} bytes"))
            return None
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        problems.append(Problem(filename, None, None, f"cannot read: {exc.strerror or exc}"))
        return None
    if len(data) > max_bytes:  # grew while we looked
        problems.append(Problem(filename, None, None, f"file is over the limit of {max_bytes} bytes"))
        return None
    return data


def parse_number(cell: str) -> float | None:
    """Strictly parse a decimal number; None if the cell is not one (``nan``/``inf`` too)."""
    if not _NUM.match(cell):
        return None
    return float(cell)


# --------------------------------------------------------------------------- parsing

@dataclass(frozen=True)
class ParsedTable:
    """The result of :func:`parse_table`.

    Attributes
    ----------
    frame : pandas.DataFrame or None
        None when the header could not be understood.
    problems : list of Problem
        Empty when the table is valid.
    notes : list of str
        Harmless repairs made (e.g. a polygon closed).
    rows : tuple of int
        File line number of each frame row.
    """

    frame: pd.DataFrame | None
    problems: list[Problem]
    notes: list[str]
    rows: tuple[int, ...]


def parse_table(text: str, kind: str, *, filename: str = "<table>",
                source: str | None = None, check_values: bool = True) -> ParsedTable:
    """Parse two-row-header CSV text into a pint-pandas frame, collecting every problem.

    Parameters
    ----------
    text : str
        The file content.
    kind : str
        A key of :data:`KINDS`.
    filename : str
        Used in problem records.
    source : str, optional
        Key of :data:`labdata.nomenclature.SOURCE_ALIASES` to map foreign column names.
    check_values : bool
        Also run the kind's value checks (:func:`check_table`).

    Returns
    -------
    ParsedTable
    """
    spec = KINDS[kind]
    problems: list[Problem] = []
    notes: list[str] = []
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    records: list[tuple[int, list[str]]] = []
    try:
        for fields in reader:
            if not fields or (len(fields) == 1 and not fields[0].strip()):
                continue  # a blank line
            records.append((reader.line_num, fields))
    except csv.Error as exc:
        problems.append(Problem(filename, reader.line_num, None, f"malformed CSV: {exc}"))
        return ParsedTable(None, problems, notes, ())
    if len(records) < 2:
        problems.append(Problem(filename, None, None,
                                "truncated or empty: a table needs a name row, a unit row and data"))
        return ParsedTable(None, problems, notes, ())
    (name_line, names), (unit_line, units) = records[0], records[1]
    data = records[2:]
    if not data:
        problems.append(Problem(filename, None, None, "no data rows (truncated file?)"))

    # --- header: names
    canon: list[str | None] = []
    seen: set[str] = set()
    for raw in names:
        c = canonical_name(raw, source)
        if c is None:
            problems.append(Problem(filename, name_line, raw.strip(),
                                    f"unknown column for a {kind} table "
                                    f"(allowed: {', '.join(spec.columns)})"))
        elif c not in spec.columns:
            problems.append(Problem(filename, name_line, raw.strip(),
                                    f"column not allowed in a {kind} table "
                                    f"(allowed: {', '.join(spec.columns)})"))
            c = None
        elif c in seen:
            problems.append(Problem(filename, name_line, raw.strip(), "duplicate column"))
            c = None
        else:
            seen.add(c)
        canon.append(c)
    for req in spec.required:
        if req not in seen:
            problems.append(Problem(filename, name_line, req, "missing required column"))

    # --- header: units
    if len(units) != len(names):
        problems.append(Problem(filename, unit_line, None,
                                f"unit row has {len(units)} cells, name row has {len(names)}"))
    col_units: dict[str, object] = {}
    for i, c in enumerate(canon):
        if c is None:
            continue
        col = COLUMNS[c]
        cell = units[i].strip() if i < len(units) else ""
        if col.kind == TEXT:
            if cell:
                problems.append(Problem(filename, unit_line, c,
                                        f"text column must have an empty unit cell, found {cell!r}"))
            continue
        if not cell:
            problems.append(Problem(filename, unit_line, c,
                                    f"missing unit (expected {col.expected()})"))
            continue
        try:
            u = parse_unit(cell)
        except ValueError as exc:
            problems.append(Problem(filename, unit_line, c, str(exc)))
            continue
        if not col.accepts(u):
            got = str(u.dimensionality) if u.dimensionality else "dimensionless"
            problems.append(Problem(filename, unit_line, c,
                                    f"unit {cell!r} is {got}; expected {col.expected()}"))
            continue
        col_units[c] = u

    # --- data
    values: dict[str, list] = {c: [] for c in canon if c is not None}
    rows: list[int] = []
    for line, fields in data:
        if len(fields) != len(names):
            problems.append(Problem(filename, line, None,
                                    f"expected {len(names)} fields, found {len(fields)} "
                                    "(truncated or malformed row)"))
            continue
        rows.append(line)
        for i, c in enumerate(canon):
            if c is None:
                continue
            cell = fields[i]
            col = COLUMNS[c]
            if col.kind == TEXT:
                if _CONTROL.search(cell):
                    problems.append(Problem(filename, line, c, "control character in text"))
                values[c].append(cell)
                continue
            s = cell.strip()
            if not s:
                if c in spec.nullable:
                    values[c].append(math.nan)
                else:
                    problems.append(Problem(filename, line, c, "missing value (empty cell)"))
                    values[c].append(math.nan)
                continue
            v = parse_number(s)
            if v is None:
                if s.lower() in _NAN_WORDS:
                    msg = ("NaN is not allowed" if c not in spec.nullable
                           else "write a missing value as an empty cell, not NaN")
                elif s.lower().lstrip("+-") in {"inf", "infinity"}:
                    msg = "not a finite number"
                else:
                    msg = f"not a number: {s[:40]!r}"
                problems.append(Problem(filename, line, c, msg))
                values[c].append(math.nan)
            elif not math.isfinite(v):
                problems.append(Problem(filename, line, c, "not a finite number"))
                values[c].append(math.nan)
            else:
                values[c].append(v)

    complete = all(c in seen for c in spec.required) and all(
        c in col_units for c in seen if COLUMNS[c].kind != TEXT)
    usable = [c for c in spec.columns
              if c in values and (COLUMNS[c].kind == TEXT or c in col_units)]
    frame = pd.DataFrame({
        c: (pd.Series(values[c], dtype=object).astype(str) if COLUMNS[c].kind == TEXT
            else quantity_series(values[c], col_units[c]))
        for c in usable
    })
    if check_values:
        # on a partial frame too, so that every problem is found in one pass
        frame, more, fixes = check_table(frame, kind, filename=filename, rows=tuple(rows))
        problems.extend(more)
        notes.extend(fixes)
    if not complete:
        return ParsedTable(None, problems, notes, tuple(rows))
    return ParsedTable(frame, problems, notes, tuple(rows))


# --------------------------------------------------------------------------- value checks

def _orient(ax, ay, bx, by, cx, cy):
    return np.sign((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))


def polygon_self_intersections(x: np.ndarray, y: np.ndarray) -> list[tuple[int, int]]:
    """Pairs of non-adjacent edges of a closed polygon that touch or cross.

    Parameters
    ----------
    x, y : numpy.ndarray
        Vertices [any length unit, the same for both], first == last (closed).

    Returns
    -------
    list of (int, int)
        Edge indices (edge k joins vertex k and k + 1); empty for a simple polygon.
        Adjacent edges that fold back onto each other count as touching.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    keep = np.ones(len(x), bool)
    keep[1:] = (np.diff(x) != 0) | (np.diff(y) != 0)  # drop repeated vertices for the test
    idx = np.flatnonzero(keep)
    x, y = x[idx], y[idx]
    n = len(x) - 1  # number of edges
    hits: list[tuple[int, int]] = []
    if n < 3:
        return hits
    ax, ay, bx, by = x[:-1], y[:-1], x[1:], y[1:]
    for i in range(n):
        # adjacent edges folding back (a spike): collinear and pointing backwards
        j = (i + 1) % n
        cross = (bx[i] - ax[i]) * (by[j] - ay[j]) - (by[i] - ay[i]) * (bx[j] - ax[j])
        dot = (bx[i] - ax[i]) * (bx[j] - ax[j]) + (by[i] - ay[i]) * (by[j] - ay[j])
        if cross == 0 and dot < 0:
            hits.append((int(idx[i]), int(idx[j])))
        js = np.arange(i + 2, n)
        if i == 0:
            js = js[js != n - 1]
        if js.size == 0:
            continue
        o1 = _orient(ax[i], ay[i], bx[i], by[i], ax[js], ay[js])
        o2 = _orient(ax[i], ay[i], bx[i], by[i], bx[js], by[js])
        o3 = _orient(ax[js], ay[js], bx[js], by[js], ax[i], ay[i])
        o4 = _orient(ax[js], ay[js], bx[js], by[js], bx[i], by[i])
        proper = (o1 != o2) & (o3 != o4) & (o1 * o2 <= 0) & (o3 * o4 <= 0)

        def on_seg(px, py, qx, qy, rx, ry):
            return ((np.minimum(px, qx) <= rx) & (rx <= np.maximum(px, qx))
                    & (np.minimum(py, qy) <= ry) & (ry <= np.maximum(py, qy)))

        touch = (((o1 == 0) & on_seg(ax[i], ay[i], bx[i], by[i], ax[js], ay[js]))
                 | ((o2 == 0) & on_seg(ax[i], ay[i], bx[i], by[i], bx[js], by[js]))
                 | ((o3 == 0) & on_seg(ax[js], ay[js], bx[js], by[js], ax[i], ay[i]))
                 | ((o4 == 0) & on_seg(ax[js], ay[js], bx[js], by[js], bx[i], by[i])))
        for j in js[proper | touch]:
            hits.append((int(idx[i]), int(idx[j])))
    return hits


def check_table(frame: pd.DataFrame, kind: str, *, filename: str = "<table>",
                rows: tuple[int, ...] | None = None):
    """Check a parsed table's values against its kind's rules.

    Rules: releases — safe unique experiment ids, mass > 0, r0 > 0, h0 > 0 (if given),
    A > 0 (if given), slope in [0°, 90°), bulk density > 0, grain diameter > 0, a valid
    ``h0_source`` that has its value; perimeter — at least three distinct vertices, closed
    (an open ring is closed by repeating its first vertex: a note, not an error), not
    self-intersecting; profile — depth >= 0; front — t strictly increasing; materials —
    positive sizes and densities, min <= mean <= max, uncertainties >= 0.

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
                p(i, col, f"must be {'> 0' if strict else '>= 0'}, got {v!r} {unit}")

    if kind == "releases":
        seen: dict[str, int] = {}
        for i, eid in enumerate(texts("experiment_id")):
            if not EXPERIMENT_ID.match(eid):
                p(i, "experiment_id", f"unsafe experiment id {eid!r} (allowed: letters, digits, "
                                      "'_', '.', '-', starting with a letter or digit, 1-64 chars)")
            key = eid.casefold()
            if key in seen:
                p(i, "experiment_id", f"duplicate experiment id {eid!r} (also row {rows[seen[key]]})")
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
                p(i, "slope", f"slope must be in [0, 90) degrees, got {s!r} degree")
        if "h0_source" in frame.columns:
            for i, src in enumerate(frame["h0_source"]):
                if src == "":
                    continue
                if src not in H0_SOURCES:
                    p(i, "h0_source", f"unknown h0_source {src!r} (one of {', '.join(H0_SOURCES)})")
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
        x = mags("x", frame["x"].pint.units)
        y = mags("y", frame["x"].pint.units)
        distinct = {(a, b) for a, b in zip(x, y)}
        if np.isnan(x).any() or np.isnan(y).any():
            pass  # bad cells already reported; the geometry cannot be checked
        elif len(distinct) < 3:
            p(None, None, f"a perimeter needs at least 3 distinct vertices, found {len(distinct)}")
        else:
            if x[0] != x[-1] or y[0] != y[-1]:
                first = frame.iloc[[0]]
                frame = pd.concat([frame, first], ignore_index=True)
                rows = rows + (rows[-1] + 1,)
                x = np.append(x, x[0])
                y = np.append(y, y[0])
                notes.append(f"{filename}: perimeter was open; closed it by repeating the first "
                             f"vertex (row {rows[0]}) at the end")
            for a, b in polygon_self_intersections(x, y):
                p(a, None, f"perimeter is self-intersecting: edge from row {rows[a]} to row "
                           f"{rows[a + 1] if a + 1 < len(rows) else rows[0]} meets edge from row "
                           f"{rows[b]} to row {rows[b + 1] if b + 1 < len(rows) else rows[0]}")
    elif kind == "profile":
        positive("depth", "m", strict=False)
    elif kind == "front":
        t = mags("t", "s")
        for i in range(1, len(t)):
            if math.isnan(t[i]) or math.isnan(t[i - 1]):
                continue
            if not t[i] > t[i - 1]:
                p(i, "t", f"times must be strictly increasing ({t[i]!r} s after {t[i - 1]!r} s "
                          f"in row {rows[i - 1]})")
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
                    p(i, col, f"unknown value {v!r} (one of {', '.join(allowed)})")
        seen_ids: dict[str, int] = {}
        for i, cid in enumerate(texts("claim_id")):
            if cid in seen_ids:
                p(i, "claim_id", f"duplicate claim id {cid!r}")
            seen_ids[cid] = i
    elif kind in ("friction_sets", "best_fits"):
        for i, fm in enumerate(texts("friction_model")):
            if fm not in FRICTION_MODELS:
                p(i, "friction_model", f"unknown friction model {fm!r} (one of {FRICTION_MODELS})")
    return frame, problems, notes


# --------------------------------------------------------------------------- reading / writing

def read_table(path, kind: str | None = None, *, source: str | None = None,
               max_bytes: int = DEFAULT_MAX_BYTES) -> pd.DataFrame:
    """Read a two-row-header CSV file into a pint-pandas frame.

    Parameters
    ----------
    path : str or os.PathLike
    kind : str, optional
        Table kind; by default the file stem (``releases.csv`` -> ``releases``;
        ``release.csv`` is read as ``releases``).
    source : str, optional
        Name mapping for foreign column names.
    max_bytes : int
        Size limit [bytes].

    Returns
    -------
    pandas.DataFrame
        Numeric columns as ``pint[unit]`` with float64 magnitudes, text columns as str.

    Raises
    ------
    TableError
        Listing every problem with file, row and column.
    """
    path = Path(path)
    kind = kind or {"release": "releases"}.get(path.stem, path.stem)
    if kind not in KINDS:
        raise ValueError(f"unknown table kind {kind!r} (one of {', '.join(KINDS)})")
    problems: list[Problem] = []
    data = read_limited(path, max_bytes, str(path), problems)
    text = decode_bytes(data, str(path), problems) if data is not None else None
    if text is None:
        raise TableError(problems)
    parsed = parse_table(text, kind, filename=str(path), source=source)
    if parsed.problems:
        raise TableError(parsed.problems)
    return parsed.frame


def _format_float(v: float) -> str:
    return "" if math.isnan(v) else repr(float(v))


def format_table(frame: pd.DataFrame, kind: str) -> str:
    """Render a frame as two-row-header CSV text (the inverse of :func:`parse_table`).

    Parameters
    ----------
    frame : pandas.DataFrame
        Columns from the kind's schema; numeric ones must be pint-pandas columns.
    kind : str

    Returns
    -------
    str
    """
    spec = KINDS[kind]
    unknown = [c for c in frame.columns if c not in spec.columns]
    if unknown:
        raise ValueError(f"columns not allowed in a {kind} table: {unknown}")
    missing = [c for c in spec.required if c not in frame.columns]
    if missing:
        raise ValueError(f"a {kind} table needs columns {missing}")
    cols = [c for c in spec.columns if c in frame.columns]
    unit_row, cells = [], []
    for c in cols:
        s = frame[c]
        if COLUMNS[c].kind == TEXT:
            unit_row.append("")
            cells.append(["" if (v is None or (isinstance(v, float) and math.isnan(v))) else str(v)
                          for v in s])
        else:
            if not _is_pint(s):
                raise ValueError(f"column {c!r} has no unit (build it with quantity_series)")
            unit_row.append(format_unit(s.pint.units))
            cells.append([_format_float(v) for v in magnitudes(s)])
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    w.writerow(unit_row)
    for r in zip(*cells) if cells else []:
        w.writerow(r)
    return buf.getvalue()


def atomic_write_bytes(path, data: bytes, prefix: str = ".") -> None:
    """Write a file atomically: temporary file in the same folder, fsync, :func:`os.replace`.

    Parameters
    ----------
    path : str or os.PathLike
    data : bytes
    prefix : str
        Start of the temporary file's name (``<prefix><name>.<random>.tmp``), so a caller
        can recognise and clean up temporaries left by a killed writer.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{prefix}{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)


def fsync_dir(path) -> None:
    """fsync a directory so a rename in it is durable (no-op where unsupported)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_table(frame: pd.DataFrame, path, kind: str | None = None) -> None:
    """Write a frame as two-row-header CSV, atomically.

    Parameters
    ----------
    frame : pandas.DataFrame
    path : str or os.PathLike
    kind : str, optional
        Default: the file stem, as in :func:`read_table`.
    """
    path = Path(path)
    kind = kind or {"release": "releases"}.get(path.stem, path.stem)
    atomic_write_bytes(path, format_table(frame, kind).encode("utf-8"))


__all__ = [
    "Problem", "TableError", "TableKind", "KINDS", "MEASUREMENT_KINDS", "ParsedTable",
    "EXPERIMENT_ID", "H0_SOURCES", "CLAIM_COMPARISONS", "CLAIM_DIRECTIONS",
    "CLAIM_FRICTION_MODELS", "DEFAULT_H0_SOURCE", "FRICTION_MODELS", "DEFAULT_MAX_BYTES",
    "quantity_series", "magnitudes", "column_unit", "parse_table", "check_table", "read_table",
    "format_table", "write_table", "atomic_write_bytes", "fsync_dir", "decode_bytes",
    "read_limited", "parse_number", "polygon_self_intersections",
]

