"""The blocks of a report: plain data that every report writer renders.

:class:`Document` holds :class:`Section` s of :class:`Paragraph`, :class:`Table` and
:class:`Figure` blocks (see :mod:`reports.document`, which builds them from a harness
result); :func:`cell_text` is the one text form of a table cell.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

_B64 = re.compile(r"[A-Za-z0-9+/]*={0,2}")


def cell_text(v) -> str:
    """The one text form of a table cell: '' for None and non-finite floats, floats to 4
    significant digits, booleans as yes/no, anything else ``str``."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else ""
    return str(v)


def unit_label(unit: str) -> str:
    """A column header's unit: ``[m]``, ``[s]``, ``[-]`` for a dimensionless measure."""
    return f"[{unit or '-'}]"


def unit_groups(rows) -> list:
    """Comparison rows split by their ``unit``: ``[(unit, rows), ...]`` in the order each
    unit first appears, so that every table of them can carry its unit in its header."""
    groups: dict = {}
    for r in rows:
        groups.setdefault(r.unit or "", []).append(r)
    return list(groups.items())


@dataclass
class Paragraph:
    """A paragraph of plain text; ``note`` renders it small."""

    text: str
    note: bool = False
    detail: bool = False


@dataclass
class Table:
    """A table: a header and rows of cells (str, int, float, bool or None).

    ``verdict_col`` names the column whose value (pass/fail/...) colours its cell in HTML.
    """

    head: list
    rows: list
    verdict_col: int | None = None
    detail: bool = False

    def text_rows(self) -> list[list[str]]:
        """Every row with its cells as :func:`cell_text`."""
        return [[cell_text(c) for c in r] for r in self.rows]


@dataclass
class Figure:
    """A figure: its caption and a PNG as base64 text."""

    caption: str
    png_base64: str
    detail: bool = False

    def __post_init__(self):
        if not isinstance(self.png_base64, str) or not _B64.fullmatch(self.png_base64):
            raise ValueError("Figure.png_base64 must be base64 text")


@dataclass
class Section:
    """A titled section of blocks (:class:`Paragraph`, :class:`Table`, :class:`Figure` or a
    nested :class:`Section`); ``key`` is a stable name for :meth:`Document.section` and the
    page's anchor; ``collapsed`` folds it in the HTML page (a long list a reader opens on
    demand)."""

    key: str
    title: str
    blocks: list = field(default_factory=list)
    detail: bool = False
    collapsed: bool = False


@dataclass
class Document:
    """A whole report (see the module docstring)."""

    title: str
    meta: list
    sections: list = field(default_factory=list)
    exit_code: int = 0
    runs: dict = field(default_factory=dict)
    verdict: dict = field(default_factory=dict)
    versions: dict = field(default_factory=dict)

    @property
    def footer(self) -> str:
        """The footer line: the software versions that made the report ('' if none)."""
        return versions_text(self.versions)

    @property
    def summary(self) -> Table:
        """The table of counts per tier (first block of the ``summary`` section)."""
        return self.section("summary").blocks[0]

    def section(self, key: str) -> Section:
        """The section (at any depth) with this key; KeyError if none."""
        todo = list(self.sections)
        while todo:
            s = todo.pop(0)
            if s.key == key:
                return s
            todo += [b for b in s.blocks if isinstance(b, Section)]
        raise KeyError(key)


def versions_text(versions: dict) -> str:
    """The versions of a run as one line, ``Made with slumplab <version>, numba <version>,
    numpy <version>.`` ('' when none is known).

    Parameters
    ----------
    versions : dict of str to str or None
        :func:`slumplab._version.software_versions` of the run.
    """
    known = [f"{k} {v}" for k, v in (versions or {}).items() if v]
    return f"Made with {', '.join(known)}." if known else ""
