"""Files of a user store beside the tables: checksums, the manifest, table-wide uncertainties."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pandas as pd
import tomli_w

from .columns import quantity_series
from .safeio import atomic_write_bytes
from .safetoml import load_toml
from .schema import KINDS, UNCERTAINTY_SUFFIX
from .units import format_unit, parse_quantity

MANIFEST = "MANIFEST.sha256"
UNCERTAINTY_FILE = "uncertainty.toml"


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def verify_manifest(folder: Path) -> list[str]:
    """Compare an experiment folder with its ``MANIFEST.sha256``; one line per mismatch."""
    mpath = folder / MANIFEST
    if not mpath.is_file():
        return [f"{MANIFEST} missing"]
    listed: dict[str, str] = {}
    for line in mpath.read_text(encoding="utf-8").splitlines():
        if not line.strip():
            continue
        digest, _, rel = line.partition("  ")
        listed[rel] = digest
    problems = []
    actual = {str(p.relative_to(folder)).replace(os.sep, "/"): p
              for p in folder.rglob("*") if p.is_file() and p.name != MANIFEST}
    for rel, digest in listed.items():
        if rel not in actual:
            problems.append(f"{rel}: listed in {MANIFEST} but missing")
        elif sha256_file(actual[rel]) != digest:
            problems.append(f"{rel}: SHA-256 differs from {MANIFEST} (file changed)")
    for rel in actual:
        if rel not in listed:
            problems.append(f"{rel}: not listed in {MANIFEST}")
    return problems


def write_manifest(folder: Path) -> None:
    """Write ``MANIFEST.sha256``: the SHA-256 of every other file under ``folder``."""
    lines = []
    for p in sorted(folder.rglob("*")):
        if p.is_file() and p.name != MANIFEST:
            rel = p.relative_to(folder).as_posix()
            lines.append(f"{sha256_file(p)}  {rel}")
    atomic_write_bytes(folder / MANIFEST, ("\n".join(lines) + "\n").encode("utf-8"))


def read_uncertainty_file(path: Path) -> dict:
    """Table-wide uncertainties of an experiment: ``{kind: {column: Quantity}}`` ({} if none).

    The file (``uncertainty.toml``, written by ingest) holds one table per measurement kind,
    e.g. ``[perimeter]`` with ``x = "0.2 centimeter"``.
    """
    if not path.is_file():
        return {}
    doc = load_toml(path)
    out = {}
    for kind, cols in doc.items():
        if kind not in KINDS or not isinstance(cols, dict):
            raise ValueError(f"{path}: unknown table {kind!r}")
        out[kind] = {c: parse_quantity(v) for c, v in cols.items()}
    return out


def format_uncertainty_file(table_u: dict) -> bytes:
    """The text of ``uncertainty.toml`` for ``{kind: {column: Quantity}}`` (tomli-w)."""
    doc = {kind: {c: f"{float(q.magnitude)!r} {format_unit(q.units)}"
                  for c, q in table_u[kind].items()} for kind in sorted(table_u)}
    return tomli_w.dumps(doc).encode("utf-8")


def with_uncertainty(frame: pd.DataFrame, kind: str, table_u: dict | None) -> pd.DataFrame:
    """A measurement table as :meth:`labdata.store.Store.measurements` gives it.

    Uncertainty columns in the file are kept (``attrs["uncertainty_source"] = "column"``); a
    table-wide uncertainty becomes a constant ``<column>_uncertainty`` column (``"table"``);
    without either no uncertainty column is added (``None``: not stated, never zero).
    """
    spec = KINDS[kind]
    if any(c.endswith(UNCERTAINTY_SUFFIX) for c in frame.columns):
        frame.attrs["uncertainty_source"] = "column"
        return frame
    if not table_u:
        frame.attrs["uncertainty_source"] = None
        return frame
    out = frame.copy()
    for c, q in table_u.items():
        out[c + UNCERTAINTY_SUFFIX] = quantity_series([float(q.magnitude)] * len(out), q.units)
    out = out[[c for c in spec.columns if c in out.columns]]
    out.attrs["uncertainty_source"] = "table"
    return out


__all__ = ["MANIFEST", "UNCERTAINTY_FILE", "sha256_file", "verify_manifest", "write_manifest",
           "read_uncertainty_file", "format_uncertainty_file", "with_uncertainty"]
