"""Friction parameter sets saved in a user store (the result of ``slumplab calibrate --save``).

Layout::

    <store>/friction_sets/<name>/friction_sets.csv   one row per friction law of the set
                                                     (the ``friction_sets`` table kind:
                                                     set_id, friction_model, delta,
                                                     delta_s, delta_2 [degree], i0)
    <store>/friction_sets/<name>/provenance.json     where the set came from: experiments,
                                                     objective, resolution, solver version,
                                                     date, 95 % intervals (free-form JSON)
    <store>/friction_sets/<name>/MANIFEST.sha256     SHA-256 of both files
    <store>/.history/.friction_sets/<name>/<stamp>/  previous versions (kept by ``force``)

A set is written like an ingest (:mod:`labdata.ingest`): validated first, then staged
complete and renamed in under the store lock (:meth:`labdata.store.Store.writing`,
:mod:`labdata.txn`); an existing name is replaced only with ``force`` and its previous
version is kept.  The bundled Table II (:meth:`labdata.store.Store.friction_sets`) is
untouched: a saved set is found only by its name.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from . import txn
from .bundled import StoreError
from .columns import quantity_series
from .csvtable import format_table, parse_table, read_table
from .rules import check_table
from .safeio import atomic_write_bytes, decode_bytes, read_limited
from .schema import EXPERIMENT_ID, KINDS, TableError, echo, format_problems, name_problem
from .storefiles import verify_manifest

SECTION = "friction_sets"
TABLE = "friction_sets.csv"
PROVENANCE = "provenance.json"
#: Size limit of a provenance file [bytes].
MAX_PROVENANCE_BYTES = 4 * 1024 * 1024

_UNITS = {"delta": "degree", "delta_s": "degree", "delta_2": "degree", "i0": "dimensionless"}


class SavedSetError(StoreError):
    """A saved friction parameter set that cannot be read or written (nothing was written)."""


@dataclass(frozen=True)
class SavedSet:
    """A friction parameter set read from a user store.

    Attributes
    ----------
    name : str
    frame : pandas.DataFrame
        The ``friction_sets`` table (angles as pint ``degree`` columns).
    provenance : dict
    folder : pathlib.Path
    """

    name: str
    frame: pd.DataFrame
    provenance: dict
    folder: Path


@dataclass(frozen=True)
class SaveResult:
    """What :func:`save_set` did: the folder, whether it is new, where the old one went."""

    name: str
    folder: Path
    created: bool
    history: Path | None


def _section(store) -> Path | None:
    return None if store.root is None else store.root / SECTION


def _folders(store) -> dict[str, Path]:
    base = _section(store)
    out: dict[str, Path] = {}
    if base is not None and base.is_dir() and not base.is_symlink():
        out = {p.name: p for p in sorted(base.iterdir())
               if p.is_dir() and not p.is_symlink() and name_problem(p.name) is None}
    if store.root is not None:
        for target, kept in txn.interrupted(store.root):
            # a save killed between its two renames: the previous version is the current one
            if target.parent == base and target.name not in out and kept.is_dir():
                out[target.name] = kept
    return out


def saved_set_names(store) -> list[str]:
    """Names of the friction parameter sets saved in the store (sorted)."""
    with store.reading():
        return sorted(_folders(store))


def check_name(store, name: str, force: bool = False) -> None:
    """Refuse a name before any work: unsafe, no user store, or taken without ``force``.

    Raises
    ------
    SavedSetError
    """
    why = name_problem(name, EXPERIMENT_ID, "parameter set name")
    if why is not None:
        raise SavedSetError(why)
    if store.root is None:
        raise SavedSetError("no user store to save into: give --store DIR (or set "
                            "SLUMPLAB_STORE)")
    if not force and name in saved_set_names(store):
        raise SavedSetError(f"a friction parameter set {name!r} is already saved in "
                            f"{store.root}: use --force to replace it (the previous version "
                            "is kept in .history)")


def load_saved_set(store, name: str) -> SavedSet:
    """Read a saved set, checking its files against the manifest.

    Raises
    ------
    SavedSetError
        For an unknown name (the message lists the saved ones) or a damaged set.
    """
    with store.reading():
        folders = _folders(store)
        if name not in folders:
            have = ", ".join(sorted(folders)) or "none"
            where = store.root if store.root is not None else "(no user store given)"
            raise SavedSetError(f"unknown friction parameter set {echo(name)} in store {where} "
                                f"(saved sets: {have})")
        folder = folders[name]
        bad = verify_manifest(folder)
        if bad:
            raise SavedSetError(f"saved set {name!r} is damaged: " + "; ".join(bad))
        try:
            frame = read_table(folder / TABLE, "friction_sets")
        except TableError as exc:
            raise SavedSetError(str(exc)) from None
        problems: list = []
        path = folder / PROVENANCE
        data = read_limited(path, MAX_PROVENANCE_BYTES, str(path), problems)
        text = decode_bytes(data, str(path), problems) if data is not None else None
        try:
            prov = json.loads(text) if text is not None else None
        except ValueError as exc:
            problems.append(f"{path}: not JSON ({exc})")
            prov = None
        if not isinstance(prov, dict):
            msgs = [p if isinstance(p, str) else str(p) for p in problems]
            raise SavedSetError(f"saved set {name!r}: unreadable provenance "
                                f"({'; '.join(msgs) or 'not a JSON object'})")
    return SavedSet(name, frame, prov, folder)


def set_frame(rows: list[dict]) -> pd.DataFrame:
    """A ``friction_sets`` table from rows of plain values (angles [degree], i0 [-]).

    Raises
    ------
    SavedSetError
        When a row breaks the table kind's rules (e.g. an unknown friction model).
    """
    cols = [c for c in KINDS["friction_sets"].columns if any(c in r for r in rows)]
    data = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        if c in _UNITS:
            data[c] = quantity_series([math.nan if v is None else float(v) for v in vals],
                                      _UNITS[c])
        else:
            data[c] = ["" if v is None else str(v) for v in vals]
    frame = pd.DataFrame(data)
    frame, problems, _ = check_table(frame, "friction_sets", filename=TABLE)
    if problems:
        raise SavedSetError("\n".join(format_problems(problems)))
    return frame


def save_set(store, name: str, rows: list[dict], provenance: dict,
             force: bool = False) -> SaveResult:
    """Write a friction parameter set into the user store, atomically, under its lock.

    Parameters
    ----------
    store : labdata.store.Store
        A store with a user folder.
    name : str
        A safe name (the rules of an experiment id).
    rows : list of dict
        One per friction law: ``set_id``, ``friction_model``, and ``delta`` or ``delta_s``
        / ``delta_2`` [degree], ``i0`` [-], optional ``source`` / ``notes``.
    provenance : dict
        JSON-serialisable (NaN refused).
    force : bool
        Replace a set of that name; the previous version goes to
        ``<store>/.history/.friction_sets/<name>/<timestamp>/``.

    Raises
    ------
    SavedSetError
        Bad name, name taken without ``force``, bad rows; nothing was written.
    """
    check_name(store, name, force)
    text = format_table(set_frame(rows), "friction_sets")
    parsed = parse_table(text, "friction_sets", filename=TABLE)   # what a reader will get
    if parsed.problems:
        raise SavedSetError("\n".join(format_problems(parsed.problems)))
    try:
        prov = json.dumps(provenance, indent=1, allow_nan=False)
    except ValueError as exc:
        raise SavedSetError(f"provenance of {name!r} is not plain JSON: {exc}") from None
    with store.writing():
        check_name(store, name, force)                   # again, now under the lock
        with store.stage(name, SECTION) as staged:
            for old in staged.folder.iterdir():           # a new version, not a merge
                old.unlink()
            atomic_write_bytes(staged.folder / TABLE, text.encode("utf-8"))
            atomic_write_bytes(staged.folder / PROVENANCE, (prov + "\n").encode("utf-8"))
    return SaveResult(name, store.root / SECTION / name, staged.created, staged.history)


__all__ = ["SECTION", "TABLE", "PROVENANCE", "SavedSet", "SaveResult", "SavedSetError",
           "saved_set_names", "check_name", "load_saved_set", "set_frame", "save_set"]
