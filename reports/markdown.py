"""Markdown summary of a harness run (figures are in the HTML page)."""

from __future__ import annotations

import math

_TIERS = ("verification", "reproduction", "validation")


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.4g}"
    return str(v).replace("|", "\\|").replace("\n", " ").replace("\r", " ")


def _table(head, rows) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in rows]
    return out


def render_markdown(result, *, title="slumplab validate", meta=None) -> str:
    """The Markdown summary: counts per tier, tiers 1-2 in full, tier 3 failures and passes,
    the paper's stated comparisons beside ours, edge sensitivity, the resolution used."""
    meta = meta or {}
    s = result.summary
    lines = [f"# {_cell(title)}", ""]
    lines.append(f"- Resolution: {_cell(result.resolution.describe())}")
    lines.append(f"- Gate: `{_cell(result.gate)}`; exit code **{result.exit_code}** "
                 f"({'every gated comparison passes' if result.exit_code == 0 else 'a gated comparison fails'})")
    lines.append(f"- Tolerances: {_cell(result.tolerance_source)}; parameter sets: {_cell(result.selection)}")
    lines.append(f"- Store: {_cell(result.store)}")
    c = result.cache
    lines.append(f"- Runs: {c.get('runs')} ({c.get('hits')} from the cache, {c.get('writes')} computed); "
                 f"total {result.timing.get('total_s', 0):.1f} s")
    for k, v in meta.items():
        lines.append(f"- {_cell(k)}: {_cell(v)}")
    lines += ["", "## Summary", ""]
    lines += _table(["tier", "pass", "fail", "not measured", "not yet", "gated", "gated fail"],
                    [[t, s[t]["pass"], s[t]["fail"], s[t]["not measured"], s[t]["not yet"],
                      s[t]["gated"], s[t]["gated_fail"]] for t in _TIERS])
    lines += ["", "'not measured' and 'not yet' are never a pass and never gate.", ""]
    head = ["case", "metric", "predicted", "reference", "error", "tolerance", "verdict", "reason"]
    for tier in ("verification", "reproduction"):
        lines += [f"## {tier.capitalize()}", ""]
        lines += _table(head, [[r.case_id, r.metric, r.predicted, r.measured, r.error,
                                r.tolerance, r.verdict, r.reason]
                               for r in result.rows if r.tier == tier])
        lines.append("")
    if result.scaling_fits:
        lines += ["Fitted Section V exponents (paper: 1 for each grouping):", ""]
        lines += _table(["scaling", "exponent", "prefactor", "runs"],
                        [[k, v.get("exponent"), v.get("prefactor"), v.get("n")]
                         for k, v in result.scaling_fits.items()])
        lines.append("")
    val = [r for r in result.rows if r.tier == "validation"]
    lines += ["## Validation", ""]
    compared = [r for r in val if r.verdict in ("pass", "fail")]
    lines.append(f"{len(val)} comparisons over {len(result.cases)} cases; {len(compared)} with "
                 f"measurements, {sum(r.verdict == 'not measured' for r in val)} not measured.")
    lines.append("")
    if compared:
        lines += _table(["case", "metric", "predicted", "measured", "error", "tolerance",
                         "verdict", "gated"],
                        [[r.case_id, r.metric, r.predicted, r.measured, r.error, r.tolerance,
                          r.verdict, "yes" if r.gated else "no"] for r in compared])
        lines.append("")
    if result.edge_summary:
        lines += ["### Edge threshold sensitivity (relative change against the 1-grain default)", ""]
        lines += _table(["threshold", "metric", "cases", "median change", "largest |change|"],
                        [[e["threshold"], e["metric"], e["n"], f"{e['median_change']:+.1%}",
                          f"{e['max_abs_change']:.1%}"] for e in result.edge_summary])
        lines.append("")
    if result.claims:
        lines += ["## The paper's stated comparisons beside ours", ""]
        lines += _table(["claim", "section", "metric", "model", "scope", "paper says", "ours"],
                        [[c["claim_id"], c["section"], c["metric"], c["friction_model"],
                          c["scope"], c["stated"], c["ours"]] for c in result.claims])
        lines.append("")
    return "\n".join(lines) + "\n"


__all__ = ["render_markdown"]
