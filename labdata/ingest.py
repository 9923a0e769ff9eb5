"""Adding experiments and measurement tables to a user store, safely.

Inputs
------
*A folder* holding ``experiment.toml`` and the tables it names::

    [experiment]
    id = "lab-2024-001"              # ^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$
    description = "..."              # optional

    [release]                        # omit to add tables to an existing experiment
    material = "ballotini-100"
    grain_diameter = "100 um"
    mass = "0.5 kg"
    r0 = "5 cm"
    slope = "5 deg"
    bulk_density = "1.4 g/cm^3"
    h0 = "4.3 cm"                    # optional (measured)
    aspect_ratio = "0.86 dimensionless"   # optional (stated)
    h0_source = "mass_volume"        # optional: mass_volume (default) | measured | stated_aspect_ratio
    source = "lab book 7, p. 12"     # optional
    notes = "..."                    # optional

    [tables]
    perimeter = "perimeter.csv"      # a two-row-header table (names, units)
    [tables.front]                   # or a figure-digitiser export
    file = "front.csv"
    format = "digitizer"             # "table" (default) | "digitizer"
    x_unit = "s"                     # units of the digitiser's X and Y columns
    y_unit = "cm"
    columns = ["t", "front_position"]     # optional; default per kind
    fixed = { y = "0 cm" }           # optional: constant columns (a centre-line profile)
    source = "Fig. 7, WebPlotDigitizer"   # optional

*A single CSV file*: a two-row-header table or the two-column export of a figure digitiser
(WebPlotDigitizer-style ``x,y`` rows, with or without one header line, no unit row).  The
kind, experiment and units come from the arguments or from a sidecar ``<name>.toml``
(keys ``experiment``, ``kind``, ``format``, ``x_unit``, ``y_unit``, ``columns``, ``fixed``,
``source``) beside it.

Guarantees
----------
Everything is validated before anything is written and every problem is collected
(:class:`IngestError` lists them all with file, row and column).  Input is untrusted: TOML
through :mod:`tomllib`, CSV through :mod:`csv` with strict number parsing, unit strings
through :func:`labdata.units.parse_unit`, no pickle or eval, a size limit per file,
binary content refused, experiment ids and file names matched against safe patterns and
input files that are links or lie outside the folder refused.  A new version of the
experiment folder is staged complete and renamed in (:mod:`labdata.txn`); an existing
experiment or table is replaced only with ``force``, and the previous version is then kept in
``<store>/.history/<id>/<timestamp>/``.  The raw input files are copied into
``raw/<timestamp>/`` and every file of the experiment is listed with its SHA-256 in
``MANIFEST.sha256``.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import math
import re
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from . import txn
from .nomenclature import COLUMNS, TEXT
from .store import MANIFEST, Store, open_store, sha256_file
from .tables import (DEFAULT_MAX_BYTES, EXPERIMENT_ID, H0_SOURCES, KINDS, MEASUREMENT_KINDS,
                     ParsedTable, Problem, atomic_write_bytes, check_table, decode_bytes,
                     format_table, parse_number, parse_table, quantity_series, read_limited)
from .units import parse_quantity, parse_unit

METADATA = "experiment.toml"

#: Safe names for input files named inside experiment.toml.
SAFE_FILENAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")

#: Digitiser column names by kind (X axis first); profile needs a fixed y (or x).
DIGITIZER_COLUMNS = {"perimeter": ("x", "y"), "front": ("t", "front_position"),
                     "profile": ("x", "depth")}

_TOP_KEYS = {"experiment", "release", "tables"}
_EXPERIMENT_KEYS = {"id", "description", "source", "date", "operator"}
_RELEASE_REQUIRED = ("material", "grain_diameter", "mass", "r0", "slope", "bulk_density")
_RELEASE_OPTIONAL = ("h0", "aspect_ratio", "h0_source", "source", "notes")
_TABLE_KEYS = {"file", "format", "x_unit", "y_unit", "columns", "fixed", "source"}
_SIDECAR_KEYS = {"experiment", "kind", "format", "x_unit", "y_unit", "columns", "fixed",
                 "source"}
_FORMATS = ("table", "digitizer")


class IngestError(ValueError):
    """Invalid input; nothing was written.  ``problems`` holds every problem found."""

    def __init__(self, problems: list[Problem]):
        self.problems = list(problems)
        n = len(self.problems)
        head = f"{n} problem{'s' if n != 1 else ''} found; nothing was written:"
        super().__init__("\n".join([head] + [f"  {p}" for p in self.problems]))


@dataclass(frozen=True)
class IngestResult:
    """What an ingest did.

    Attributes
    ----------
    experiment_id : str
    store : pathlib.Path
    created : bool
        True when the experiment folder is new.
    release : bool
        True when a release record was written.
    tables : tuple of str
        Measurement kinds written.
    history : pathlib.Path or None
        Where the previous version was kept.
    notes : tuple of str
        Repairs made (e.g. a polygon closed).
    """

    experiment_id: str
    store: Path
    created: bool
    release: bool
    tables: tuple[str, ...]
    history: Path | None
    notes: tuple[str, ...]


@dataclass
class _Input:
    """One table input, resolved (mutable while collecting, never leaves this module)."""

    kind: str
    path: Path
    label: str
    fmt: str = "table"
    x_unit: str | None = None
    y_unit: str | None = None
    columns: tuple[str, ...] | None = None
    fixed: dict | None = None
    source: str = ""
    data: bytes | None = None
    parsed: ParsedTable | None = None


# --------------------------------------------------------------------------- TOML helpers

def _load_toml(path: Path, label: str, max_bytes: int, problems: list[Problem]):
    data = read_limited(path, max_bytes, label, problems)
    if data is None:
        return None, None
    text = decode_bytes(data, label, problems)
    if text is None:
        return None, data
    try:
        return tomllib.loads(text), data
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        problems.append(Problem(label, int(m.group(1)) if m else None, None,
                                f"invalid TOML: {exc}"))
        return None, data


def _unknown_keys(d: dict, allowed, label: str, prefix: str, problems: list[Problem]):
    for k in d:
        if k not in allowed:
            problems.append(Problem(label, None, f"{prefix}{k}",
                                    f"unknown key (allowed: {', '.join(sorted(allowed))})"))


def _str_field(d: dict, key: str, label: str, prefix: str, problems, required=False):
    if key not in d:
        if required:
            problems.append(Problem(label, None, f"{prefix}{key}", "missing required key"))
        return None
    v = d[key]
    if not isinstance(v, str):
        problems.append(Problem(label, None, f"{prefix}{key}",
                                f"must be a string, got {type(v).__name__}"))
        return None
    if re.search(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]", v):
        problems.append(Problem(label, None, f"{prefix}{key}", "control character in text"))
        return None
    return v


def _check_id(eid, label, column, problems) -> bool:
    if eid is None:
        return False
    if not EXPERIMENT_ID.match(eid):
        problems.append(Problem(label, None, column,
                                f"unsafe experiment id {eid!r} (allowed: letters, digits, '_', "
                                "'.', '-', starting with a letter or digit, at most 64 chars)"))
        return False
    return True


# --------------------------------------------------------------------------- release

def _release_frame(rel: dict, eid: str, label: str, problems: list[Problem]) -> pd.DataFrame | None:
    """Build and check the one-row releases frame from the ``[release]`` table."""
    _unknown_keys(rel, set(_RELEASE_REQUIRED) | set(_RELEASE_OPTIONAL), label, "release.",
                  problems)
    n_before = len(problems)
    cols: dict[str, object] = {"experiment_id": [eid]}
    for key in _RELEASE_REQUIRED + _RELEASE_OPTIONAL:
        col = COLUMNS[key]
        where = f"release.{key}"
        if key not in rel:
            if key in _RELEASE_REQUIRED:
                problems.append(Problem(label, None, where, "missing required key"))
            continue
        v = rel[key]
        if col.kind == TEXT:
            s = _str_field(rel, key, label, "release.", problems)
            if s is not None:
                cols[key] = [s]
            continue
        if not isinstance(v, str):
            problems.append(Problem(label, None, where,
                                    f"give a number with its unit as a string, e.g. "
                                    f"\"{v} {col.unit}\"" if isinstance(v, (int, float))
                                    else f"must be a string like \"1 {col.unit}\""))
            continue
        try:
            q = parse_quantity(v)
        except ValueError as exc:
            problems.append(Problem(label, None, where, str(exc)))
            continue
        if not col.accepts(q.units):
            got = str(q.units.dimensionality) if q.units.dimensionality else "dimensionless"
            problems.append(Problem(label, None, where,
                                    f"unit {str(q.units)!r} is {got}; expected {col.expected()}"))
            continue
        cols[key] = quantity_series([q.magnitude], q.units)
    src = cols.get("h0_source", [None])[0]
    if src is not None and src not in H0_SOURCES:
        problems.append(Problem(label, None, "release.h0_source",
                                f"unknown h0_source {src!r} (one of {', '.join(H0_SOURCES)})"))
    if len(problems) > n_before:
        return None
    frame = pd.DataFrame({c: cols[c] for c in KINDS["releases"].columns if c in cols})
    frame, more, _ = check_table(frame, "releases", filename=label, rows=(None,))
    for p in more:
        problems.append(Problem(label, None, f"release.{p.column}" if p.column else None,
                                p.message))
    return frame


# --------------------------------------------------------------------------- table inputs

def _looks_numeric(fields: list[str]) -> bool:
    cells = [f for f in fields if f.strip()]
    return bool(cells) and all(parse_number(f) is not None for f in cells)


def _detect_format(text: str) -> str:
    """``table`` for a two-row header (names, units), else ``digitizer``."""
    rows = []
    for fields in csv.reader(io.StringIO(text, newline="")):
        if fields and any(f.strip() for f in fields):
            rows.append(fields)
        if len(rows) == 2:
            break
    if len(rows) == 2 and not _looks_numeric(rows[0]) and not _looks_numeric(rows[1]):
        return "table"
    return "digitizer"


def parse_digitizer(text: str, kind: str, *, x_unit: str | None, y_unit: str | None,
                    columns: tuple[str, ...] | None = None, fixed: dict | None = None,
                    filename: str = "<digitizer>") -> ParsedTable:
    """Parse a figure digitiser's two-column export into a table of ``kind``.

    Parameters
    ----------
    text : str
        ``x,y`` rows (WebPlotDigitizer "CSV" export); an optional first line of column
        titles is skipped; no unit row.
    kind : str
        ``perimeter``, ``profile`` or ``front``.
    x_unit, y_unit : str
        Units of the first (X axis) and second (Y axis) column.
    columns : tuple of str, optional
        Canonical names of the two columns (default :data:`DIGITIZER_COLUMNS`).
    fixed : dict of str to str, optional
        Constant columns, e.g. ``{"y": "0 cm"}`` for a centre-line profile.
    filename : str

    Returns
    -------
    ParsedTable
    """
    problems: list[Problem] = []
    spec = KINDS[kind]
    cols = tuple(columns) if columns else DIGITIZER_COLUMNS[kind]
    fixed = dict(fixed or {})
    units = {}
    if len(cols) != 2 or len(set(cols)) != 2:
        problems.append(Problem(filename, None, None,
                                f"a digitiser export has two columns; got names {list(cols)}"))
        return ParsedTable(None, problems, [], ())
    for name, u, opt in ((cols[0], x_unit, "x_unit"), (cols[1], y_unit, "y_unit")):
        if name not in spec.columns:
            problems.append(Problem(filename, None, name,
                                    f"not a column of a {kind} table ({', '.join(spec.columns)})"))
            continue
        col = COLUMNS[name]
        if not u:
            problems.append(Problem(filename, None, name,
                                    f"no unit for the digitiser's {'X' if opt == 'x_unit' else 'Y'} "
                                    f"column (give {opt}, e.g. --{opt.replace('_', '-')} "
                                    f"{col.unit})"))
            continue
        try:
            pu = parse_unit(u)
        except ValueError as exc:
            problems.append(Problem(filename, None, name, f"{opt}: {exc}"))
            continue
        if not col.accepts(pu):
            got = str(pu.dimensionality) if pu.dimensionality else "dimensionless"
            problems.append(Problem(filename, None, name,
                                    f"{opt} {u!r} is {got}; expected {col.expected()}"))
            continue
        units[name] = pu
    fixed_q = {}
    for name, v in fixed.items():
        if name not in spec.columns or name in cols:
            problems.append(Problem(filename, None, name,
                                    f"fixed column must be a {kind} column not in the file"))
            continue
        try:
            q = parse_quantity(v) if isinstance(v, str) else None
            if q is None:
                raise ValueError("give a string like \"0 cm\"")
        except ValueError as exc:
            problems.append(Problem(filename, None, name, f"fixed value: {exc}"))
            continue
        if not COLUMNS[name].accepts(q.units):
            problems.append(Problem(filename, None, name,
                                    f"fixed value {v!r} has the wrong dimension; "
                                    f"expected {COLUMNS[name].expected()}"))
            continue
        fixed_q[name] = q
    for req in spec.required:
        if req not in cols and req not in fixed:
            problems.append(Problem(filename, None, req,
                                    f"missing required column (a {kind} digitiser export gives "
                                    f"{cols[0]}, {cols[1]}; set {req} with fixed, e.g. "
                                    f"--fixed {req}=\"0 cm\")"))
    values: list[list[float]] = [[], []]
    rows: list[int] = []
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    first = True
    try:
        for fields in reader:
            if not fields or all(not f.strip() for f in fields):
                continue
            line = reader.line_num
            while len(fields) > 2 and not fields[-1].strip():
                fields = fields[:-1]  # trailing separators some exporters add
            if first:
                first = False
                if not _looks_numeric(fields):
                    continue  # one header line of column titles
            if len(fields) != 2:
                problems.append(Problem(filename, line, None,
                                        f"expected 2 fields (x,y), found {len(fields)}"))
                continue
            rows.append(line)
            for k in range(2):
                s = fields[k].strip()
                v = parse_number(s)
                if v is None:
                    low = s.lower()
                    msg = ("missing value (empty cell)" if not s else
                           "NaN is not allowed" if low in {"nan", "na", "n/a", "null", "none"}
                           else "not a finite number" if low.lstrip("+-") in {"inf", "infinity"}
                           else f"not a number: {s[:40]!r}")
                    problems.append(Problem(filename, line, cols[k], msg))
                    v = math.nan
                elif not math.isfinite(v):
                    problems.append(Problem(filename, line, cols[k], "not a finite number"))
                    v = math.nan
                values[k].append(v)
    except csv.Error as exc:
        problems.append(Problem(filename, reader.line_num, None, f"malformed CSV: {exc}"))
        return ParsedTable(None, problems, [], tuple(rows))
    if not rows:
        problems.append(Problem(filename, None, None, "no data rows (empty or truncated file?)"))
    if len(units) < 2 or any(r not in cols and r not in fixed_q for r in spec.required) \
            or len(fixed_q) != len(fixed):
        return ParsedTable(None, problems, [], tuple(rows))
    data = {cols[0]: quantity_series(values[0], units[cols[0]]),
            cols[1]: quantity_series(values[1], units[cols[1]])}
    for name, q in fixed_q.items():
        data[name] = quantity_series([q.magnitude] * len(rows), q.units)
    frame = pd.DataFrame({c: data[c] for c in spec.columns if c in data})
    frame, more, notes = check_table(frame, kind, filename=filename, rows=tuple(rows))
    problems.extend(more)
    return ParsedTable(frame, problems, notes, tuple(rows))


def _table_spec(kind: str, spec, label: str, folder: Path, problems: list[Problem]) -> _Input | None:
    where = f"tables.{kind}"
    if isinstance(spec, str):
        spec = {"file": spec}
    if not isinstance(spec, dict):
        problems.append(Problem(label, None, where, "must be a file name or a table"))
        return None
    _unknown_keys(spec, _TABLE_KEYS, label, f"{where}.", problems)
    name = _str_field(spec, "file", label, f"{where}.", problems, required=True)
    inp = _Input(kind, Path(), "")
    if name is not None:
        if not SAFE_FILENAME.match(name):
            problems.append(Problem(label, None, f"{where}.file",
                                    f"unsafe file name {name!r}: a plain name inside the folder "
                                    "(letters, digits, '_', '.', '-'; no '/', no '..')"))
            name = None
        else:
            inp.path = folder / name
            inp.label = f"{folder.name}/{name}"
    if not _digitizer_options(spec, inp, label, where, problems) or name is None:
        return None
    return inp


def _digitizer_options(spec: dict, inp: _Input, label: str, where: str, problems) -> bool:
    ok = True
    fmt = spec.get("format", None)
    if fmt is not None:
        if fmt not in _FORMATS:
            problems.append(Problem(label, None, f"{where}.format",
                                    f"unknown format {fmt!r} (one of {', '.join(_FORMATS)})"))
            ok = False
        else:
            inp.fmt = fmt
    for key in ("x_unit", "y_unit", "source"):
        if key in spec:
            v = _str_field(spec, key, label, f"{where}.", problems)
            ok &= v is not None
            setattr(inp, key, v if v is not None else getattr(inp, key))
    if "columns" in spec:
        c = spec["columns"]
        if not (isinstance(c, list) and all(isinstance(x, str) for x in c)):
            problems.append(Problem(label, None, f"{where}.columns", "must be a list of two names"))
            ok = False
        else:
            inp.columns = tuple(c)
    if "fixed" in spec:
        f = spec["fixed"]
        if not (isinstance(f, dict) and all(isinstance(v, str) for v in f.values())):
            problems.append(Problem(label, None, f"{where}.fixed",
                                    "must be a table of strings, e.g. { y = \"0 cm\" }"))
            ok = False
        else:
            inp.fixed = dict(f)
    return ok


def _safe_input_file(path: Path, label: str, within: Path | None, problems) -> bool:
    if path.is_symlink():
        problems.append(Problem(label, None, None, "input file is a symbolic link (refused)"))
        return False
    if not path.exists():
        problems.append(Problem(label, None, None, "file not found"))
        return False
    if within is not None:
        try:
            path.resolve().relative_to(within.resolve())
        except ValueError:
            problems.append(Problem(label, None, None, "file lies outside the ingested folder"))
            return False
    return True


def _parse_input(inp: _Input, within: Path | None, max_bytes: int, problems) -> None:
    if not _safe_input_file(inp.path, inp.label, within, problems):
        return
    data = read_limited(inp.path, max_bytes, inp.label, problems)
    if data is None:
        return
    inp.data = data
    text = decode_bytes(data, inp.label, problems)
    if text is None:
        return
    fmt = inp.fmt
    if fmt == "table" and (inp.x_unit or inp.y_unit or inp.columns or inp.fixed):
        # options only a digitiser export needs: take them as saying what the file is
        fmt = "digitizer"
    inp.fmt = fmt
    if fmt == "table" and _detect_format(text) == "digitizer":
        problems.append(Problem(inp.label, 2, None,
                                "no unit row: this looks like a digitiser export; give its "
                                "units (x_unit, y_unit / --x-unit, --y-unit)"))
        return
    if fmt == "table":
        inp.parsed = parse_table(text, inp.kind, filename=inp.label)
    else:
        inp.parsed = parse_digitizer(text, inp.kind, x_unit=inp.x_unit, y_unit=inp.y_unit,
                                     columns=inp.columns, fixed=inp.fixed, filename=inp.label)
    problems.extend(inp.parsed.problems)


# --------------------------------------------------------------------------- the plan

@dataclass
class _Plan:
    exp_id: str | None = None
    release: pd.DataFrame | None = None
    wants_release: bool = False      # the input had a [release] table (valid or not)
    inputs: list | None = None
    raw: list | None = None          # (label, stored name, bytes)
    description: str = ""


def _plan_folder(folder: Path, max_bytes: int, problems: list[Problem]) -> _Plan:
    plan = _Plan(inputs=[], raw=[])
    meta = folder / METADATA
    label = f"{folder.name}/{METADATA}"
    if not meta.is_file() or meta.is_symlink():
        problems.append(Problem(label, None, None,
                                f"no {METADATA} in the folder (it names the experiment and its "
                                "tables)"))
        return plan
    doc, data = _load_toml(meta, label, max_bytes, problems)
    if doc is None:
        return plan
    plan.raw.append((label, METADATA, data))
    _unknown_keys(doc, _TOP_KEYS, label, "", problems)
    exp = doc.get("experiment")
    if not isinstance(exp, dict):
        problems.append(Problem(label, None, "experiment", "missing [experiment] table with id"))
        exp = {}
    _unknown_keys(exp, _EXPERIMENT_KEYS, label, "experiment.", problems)
    eid = _str_field(exp, "id", label, "experiment.", problems, required=True)
    if _check_id(eid, label, "experiment.id", problems):
        plan.exp_id = eid
    for k in ("description", "source", "date", "operator"):
        if k in exp:
            _str_field(exp, k, label, "experiment.", problems)
    plan.description = exp.get("description", "") if isinstance(exp.get("description"), str) else ""
    if "release" in doc:
        plan.wants_release = True
        if not isinstance(doc["release"], dict):
            problems.append(Problem(label, None, "release", "must be a table"))
        else:
            plan.release = _release_frame(doc["release"], plan.exp_id or "placeholder", label,
                                          problems)
    tables = doc.get("tables", {})
    if not isinstance(tables, dict):
        problems.append(Problem(label, None, "tables", "must be a table"))
        tables = {}
    for kind, spec in tables.items():
        if kind not in MEASUREMENT_KINDS:
            problems.append(Problem(label, None, f"tables.{kind}",
                                    f"unknown table kind (one of {', '.join(MEASUREMENT_KINDS)})"))
            continue
        inp = _table_spec(kind, spec, label, folder, problems)
        if inp is not None:
            plan.inputs.append(inp)
    if "release" not in doc and not plan.inputs:
        problems.append(Problem(label, None, None,
                                "nothing to ingest: give a [release] table, a [tables] table, "
                                "or both"))
    names = [i.path.name for i in plan.inputs]
    for n in set(names):
        if names.count(n) > 1:
            problems.append(Problem(label, None, "tables", f"file {n!r} named for two tables"))
    for inp in plan.inputs:
        _parse_input(inp, folder, max_bytes, problems)
        if inp.data is not None:
            plan.raw.append((inp.label, inp.path.name, inp.data))
    return plan


def _safe_stored_name(name: str) -> str:
    s = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    s = s.lstrip("._-") or "input"
    return s[:128]


def _plan_file(path: Path, *, kind, experiment, fmt, x_unit, y_unit, columns, fixed,
               max_bytes, problems) -> _Plan:
    plan = _Plan(inputs=[], raw=[])
    label = str(path)
    opts: dict = {}
    sidecar = next((p for p in (path.with_suffix(".toml"), path.with_name(path.name + ".toml"))
                    if p.is_file()), None)
    if sidecar is not None:
        slabel = str(sidecar)
        doc, data = _load_toml(sidecar, slabel, max_bytes, problems)
        if doc is not None:
            plan.raw.append((slabel, _safe_stored_name(sidecar.name), data))
            _unknown_keys(doc, _SIDECAR_KEYS, slabel, "", problems)
            opts = {k: v for k, v in doc.items() if k in _SIDECAR_KEYS}
    given = {"experiment": experiment, "kind": kind, "format": fmt, "x_unit": x_unit,
             "y_unit": y_unit, "columns": list(columns) if columns else None,
             "fixed": dict(fixed) if fixed else None}
    for k, v in given.items():
        if v is None:
            continue
        if k in opts and opts[k] != v:
            problems.append(Problem(str(sidecar), None, k,
                                    f"sidecar says {opts[k]!r} but the command line says {v!r}"))
        opts[k] = v
    eid = opts.get("experiment")
    if eid is None:
        problems.append(Problem(label, None, None,
                                "no experiment id (give --experiment ID or 'experiment' in a "
                                f"sidecar {path.with_suffix('.toml').name})"))
    elif not isinstance(eid, str):
        problems.append(Problem(label, None, "experiment", "must be a string"))
    elif _check_id(eid, label, "experiment", problems):
        plan.exp_id = eid
    k = opts.get("kind")
    if k is None and path.stem in MEASUREMENT_KINDS:
        k = path.stem
    if k is None:
        problems.append(Problem(label, None, None,
                                "no table kind (give --kind perimeter|profile|front or 'kind' "
                                "in a sidecar)"))
        return plan
    if k not in MEASUREMENT_KINDS:
        problems.append(Problem(label, None, "kind",
                                f"unknown table kind {k!r} (one of {', '.join(MEASUREMENT_KINDS)})"))
        return plan
    inp = _Input(k, path, label)
    if not _digitizer_options(opts, inp, str(sidecar or label), "", problems):
        return plan
    if "format" not in opts and not (inp.x_unit or inp.y_unit or inp.columns or inp.fixed):
        inp.fmt = "table"
    plan.inputs.append(inp)
    _parse_input(inp, None, max_bytes, problems)
    if inp.data is not None:
        plan.raw.append((label, _safe_stored_name(path.name), inp.data))
    return plan


# --------------------------------------------------------------------------- writing

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + " }"
    return json.dumps(str(v), ensure_ascii=False)  # a JSON string is a valid TOML basic string


def _write_manifest(folder: Path) -> None:
    lines = []
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != MANIFEST:
            rel = p.relative_to(folder).as_posix()
            lines.append(f"{sha256_file(p)}  {rel}")
    atomic_write_bytes(folder / MANIFEST, ("\n".join(lines) + "\n").encode("utf-8"))


@contextlib.contextmanager
def _locked(root: Path):
    try:
        import fcntl
    except ImportError:  # pragma: no cover - non-POSIX
        yield
        return
    with open(root / ".lock", "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _conflicts(store: Store, plan: _Plan, force: bool, label: str) -> list[Problem]:
    """Duplicate ids / existing tables (checked before writing, and again under the lock)."""
    out: list[Problem] = []
    eid = plan.exp_id
    if eid is None:
        return out
    bundled = store._bundled_owner(eid)
    user_dirs = store._user_dirs()
    folded = {n.casefold(): n for n in user_dirs}
    for i in store.experiment_ids():
        folded.setdefault(i.casefold(), i)
    same = folded.get(eid.casefold())
    if same is not None and same != eid:
        out.append(Problem(label, None, "experiment.id",
                           f"duplicate experiment id: {eid!r} differs from existing {same!r} only "
                           "by letter case"))
        return out
    user_has_release = eid in user_dirs and (user_dirs[eid] / "release.csv").is_file()
    if plan.wants_release:
        if bundled is not None:
            out.append(Problem(label, None, "experiment.id",
                               f"duplicate experiment id {eid!r}: it is a bundled experiment of "
                               f"{bundled.name} (its release conditions cannot be replaced; to add "
                               "measurements, leave out [release])"))
        elif user_has_release and not force:
            out.append(Problem(label, None, "experiment.id",
                               f"duplicate experiment id {eid!r}: already in the store (use "
                               "--force to replace it; the previous version is kept in .history)"))
    elif bundled is None and not user_has_release:
        out.append(Problem(label, None, "experiment.id",
                           f"unknown experiment {eid!r}: give a [release] table to create it"))
    if eid in user_dirs and not force:
        for inp in plan.inputs or []:
            if (user_dirs[eid] / f"{inp.kind}.csv").is_file():
                out.append(Problem(inp.label, None, None,
                                   f"experiment {eid!r} already has a {inp.kind} table (use "
                                   "--force to replace it; the previous version is kept)"))
    return out


def ingest(path, store_dir, force: bool = False, *, kind: str | None = None,
           experiment: str | None = None, fmt: str | None = None, x_unit: str | None = None,
           y_unit: str | None = None, columns=None, fixed: dict | None = None,
           max_bytes: int = DEFAULT_MAX_BYTES) -> IngestResult:
    """Add an experiment, or measurement tables of an existing one, to a user store.

    Parameters
    ----------
    path : str or os.PathLike
        A folder holding ``experiment.toml`` and its tables, or one CSV file (a two-row-header
        table or a digitiser export, with an optional sidecar ``<name>.toml``).
    store_dir : str or os.PathLike
        The user store folder (created if missing).
    force : bool
        Replace an existing user experiment or table; the previous version is kept in
        ``<store>/.history/<id>/<timestamp>/``.  Bundled release records are never replaced.
    kind : {"perimeter", "profile", "front"}, optional
        Table kind of a single file (default: sidecar, else the file stem).
    experiment : str, optional
        Experiment id of a single file (default: sidecar).
    fmt : {"table", "digitizer"}, optional
        Format of a single file (default: detected; digitiser when units are given).
    x_unit, y_unit : str, optional
        Units of a digitiser export's X and Y columns.
    columns : sequence of str, optional
        Canonical names of a digitiser export's two columns.
    fixed : dict of str to str, optional
        Constant columns for a digitiser export, e.g. ``{"y": "0 cm"}``.
    max_bytes : int
        Size limit per input file [bytes] (default 20 MiB).

    Returns
    -------
    IngestResult

    Raises
    ------
    IngestError
        Listing every problem found (file, row, column, message).  Nothing was written.
    """
    src = Path(path)
    root = Path(store_dir).expanduser().absolute()
    problems: list[Problem] = []
    if root.exists() and not root.is_dir():
        raise IngestError([Problem(str(root), None, None, "store is not a folder")])
    store = open_store(root)  # also rolls back interrupted ingests
    if src.is_dir():
        if any(v is not None for v in (kind, experiment, fmt, x_unit, y_unit, columns, fixed)):
            problems.append(Problem(str(src), None, None,
                                    "--kind/--experiment/--x-unit/... apply to a single file; "
                                    f"a folder says all this in its {METADATA}"))
        plan = _plan_folder(src, max_bytes, problems)
        label = f"{src.name}/{METADATA}"
    elif src.is_file():
        plan = _plan_file(src, kind=kind, experiment=experiment, fmt=fmt, x_unit=x_unit,
                          y_unit=y_unit, columns=columns, fixed=fixed, max_bytes=max_bytes,
                          problems=problems)
        label = str(src)
    else:
        raise IngestError([Problem(str(src), None, None, "no such file or folder")])
    if plan.release is not None and plan.exp_id is not None:
        plan.release["experiment_id"] = [plan.exp_id]
    problems += _conflicts(store, plan, force, label)
    if problems or plan.exp_id is None:
        raise IngestError(problems or [Problem(label, None, None, "no experiment id")])

    root.mkdir(parents=True, exist_ok=True)
    notes = tuple(n for inp in plan.inputs for n in (inp.parsed.notes if inp.parsed else []))
    with _locked(root):
        again = _conflicts(open_store(root), plan, force, label)
        if again:
            raise IngestError(again)
        t = txn.new_staging(root)
        try:
            new = t / "new"
            old = root / txn.EXPERIMENTS / plan.exp_id
            created = not old.exists()
            if not created:
                shutil.copytree(old, new, symlinks=False)
            else:
                new.mkdir()
            stamp = txn.timestamp()
            if plan.release is not None:
                atomic_write_bytes(new / "release.csv",
                                   format_table(plan.release, "releases").encode("utf-8"))
            for inp in plan.inputs:
                atomic_write_bytes(new / f"{inp.kind}.csv",
                                   format_table(inp.parsed.frame, inp.kind).encode("utf-8"))
            raw_dir = new / "raw" / stamp
            raw_dir.mkdir(parents=True)
            entries = []
            for lab, name, data in plan.raw:
                atomic_write_bytes(raw_dir / name, data)
                entries.append({"file": f"raw/{stamp}/{name}", "input": lab,
                                "sha256": hashlib.sha256(data).hexdigest()})
            log = ["[[ingest]]", f"time = {_toml_value(stamp)}",
                   f"force = {_toml_value(bool(force))}",
                   f"release = {_toml_value(plan.release is not None)}",
                   f"tables = {_toml_value([i.kind for i in plan.inputs])}",
                   f"raw = {_toml_value(entries)}"]
            for inp in plan.inputs:
                opts = {"kind": inp.kind, "input": inp.label, "format": inp.fmt}
                if inp.fmt == "digitizer":
                    opts.update({"x_unit": inp.x_unit or "", "y_unit": inp.y_unit or "",
                                 "columns": list(inp.columns or DIGITIZER_COLUMNS[inp.kind])})
                    if inp.fixed:
                        opts["fixed"] = inp.fixed
                if inp.source:
                    opts["source"] = inp.source
                log.append(f"{inp.kind} = {_toml_value(opts)}")
            if notes:
                log.append(f"notes = {_toml_value(list(notes))}")
            prev = (new / "ingest.toml").read_bytes() if (new / "ingest.toml").is_file() else b""
            atomic_write_bytes(new / "ingest.toml", prev + ("\n".join(log) + "\n\n").encode())
            _write_manifest(new)
        except BaseException:
            shutil.rmtree(t, ignore_errors=True)
            txn._remove_empty_parents(root / txn.STAGING, root)
            raise
        history = txn.commit(root, plan.exp_id, t)
    return IngestResult(plan.exp_id, root, created, plan.release is not None,
                        tuple(i.kind for i in plan.inputs), history, notes)


__all__ = ["ingest", "IngestError", "IngestResult", "parse_digitizer", "METADATA",
           "DIGITIZER_COLUMNS"]
