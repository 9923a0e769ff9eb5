"""JUnit XML of a harness run: one test case per comparison, for CI systems.

Written with :mod:`xml.etree.ElementTree` (which escapes every name and message).  Each
tier is a ``<testsuite>``.  A ``<failure>`` is exactly a comparison that fails the gate
(:func:`~slumplab.validation.rows.gate_fails`: a gated ``fail``, and a gated
``inconclusive`` when ``--gate`` names ``inconclusive``), so the file has failures exactly
when the exit code is 1.  Everything else that is not a pass is ``<skipped>`` (never a
pass): ``not measured``, ``not yet``, and a ``fail`` or ``inconclusive`` the gate does not
take, whose message says why it does not gate, then its verdict (``not gated: the
reproduction tier is not in the gate (verification,validation) | fail: ...``).  Each suite
carries the gate in force as a ``<property>``.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

from slumplab.labdata.safeio import atomic_write_bytes
from slumplab.validation.rows import DEFAULT_GATE, TIERS, Gate, gate_fails

_XML_BAD = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff]")


def _t(text) -> str:
    return _XML_BAD.sub("?", str(text))


def _num(v) -> str:
    return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.6g}"


def junit_tree(rows, tiers=TIERS, gate: str = DEFAULT_GATE) -> ET.ElementTree:
    """An ElementTree ``<testsuites>`` for the comparison rows.

    Parameters
    ----------
    rows : list of Row
        Rows marked by :func:`~slumplab.validation.rows.apply_gate`.
    tiers : iterable of str
        One ``<testsuite>`` per tier, in this order.
    gate : str
        The gate in force (``HarnessResult.gate``), quoted in the messages of the checks
        that do not gate.
    """
    g = Gate(gate)
    root = ET.Element("testsuites", name="slumplab validate")
    tot = {"tests": 0, "failures": 0, "skipped": 0}
    for tier in tiers:
        rs = [r for r in rows if r.tier == tier]
        suite = ET.SubElement(root, "testsuite", name=f"slumplab.{tier}")
        n_fail = sum(gate_fails(r) for r in rs)
        n_skip = sum(r.verdict != "pass" and not gate_fails(r) for r in rs)
        suite.set("tests", str(len(rs)))
        suite.set("failures", str(n_fail))
        suite.set("errors", "0")
        suite.set("skipped", str(n_skip))
        props = ET.SubElement(suite, "properties")
        ET.SubElement(props, "property", name="gate", value=_t(gate))
        ET.SubElement(props, "property", name="gated",
                      value="true" if any(r.gated for r in rs) else "false")
        for k, v in (("tests", len(rs)), ("failures", n_fail), ("skipped", n_skip)):
            tot[k] += v
        for r in rs:
            tc = ET.SubElement(suite, "testcase", classname=_t(f"{tier}.{r.case_id}"),
                               name=_t(f"{r.metric} [{r.friction} {r.params}]".strip()))
            detail = (f"predicted={_num(r.predicted)} measured={_num(r.measured)} "
                      f"error={_num(r.error)} tolerance={_num(r.tolerance)} "
                      f"unit={r.unit or '-'} gated={'true' if r.gated else 'false'}")
            if gate_fails(r):
                el = ET.SubElement(tc, "failure", message=_t(detail),
                                   type="tolerance" if r.verdict == "fail" else "inconclusive")
                el.text = _t(r.reason)
            elif r.verdict in ("fail", "inconclusive"):
                el = ET.SubElement(tc, "skipped", message=_t(
                    f"not gated: {g.why_not(r)} | {r.verdict}: {detail}"))
                el.text = _t(r.reason)
            elif r.verdict != "pass":
                ET.SubElement(tc, "skipped", message=_t(f"{r.verdict}: {r.reason}"))
            else:
                out = ET.SubElement(tc, "system-out")
                out.text = _t(detail)
    for k, v in tot.items():
        root.set(k, str(v))
    return ET.ElementTree(root)


def write_junit(rows, path, gate: str = DEFAULT_GATE) -> Path:
    """Write the JUnit XML file atomically; returns its path.

    Parameters
    ----------
    rows : list of Row
    path : path
    gate : str
        The gate in force (see :func:`junit_tree`).
    """
    path = Path(path)
    tree = junit_tree(rows, gate=gate)
    ET.indent(tree)
    atomic_write_bytes(path, ET.tostring(tree.getroot(), encoding="utf-8",
                                         xml_declaration=True))
    return path


__all__ = ["junit_tree", "write_junit"]
