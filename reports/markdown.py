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


def _mm(dx) -> str:
    return "" if dx is None else f"{dx * 1e3:g} mm"


def cost_study_markdown(study: dict, *, level: int = 2) -> str:
    """A Markdown section of an accuracy-against-cost study (the dict of
    ``validation.studies.cost.CostStudy.as_dict`` or its saved JSON)."""
    h = "#" * level
    info = study.get("info", {})
    lines = [f"{h} Accuracy against cost", ""]
    if info:
        lines.append(f"- Grid spacings: {', '.join(_mm(d) for d in info.get('spacings_m', []))}; "
                     f"schemes: {', '.join(info.get('schemes', []))}; numba threads: "
                     f"{info.get('numba_threads')}")
        lines.append(f"- Errors: {_cell(info.get('errors'))}")
        lines.append(f"- Timing: {_cell(info.get('timing'))}")
        lines.append("")
    metrics = [m for m in ("l1_depth", "front", "x_d", "h_inf", "aspect_ratio")
               if any(r.get(m) is not None for r in study.get("rows", []))]
    lines += _table(["case", "scheme", "dx", "wall time [s]", *metrics],
                    [[r["case"], r["scheme"], _mm(r["dx_m"]), r["wall_time_s"],
                      *[r.get(m) for m in metrics]] for r in study.get("rows", [])])
    lines += ["", f"{h}# Observed order (reference scheme {info.get('reference_scheme', '')})", ""]
    oo = study.get("observed_order", {})
    lines += _table(["case", *metrics], [[c, *[v.get(m) for m in metrics]] for c, v in oo.items()])
    lines += ["", f"{h}# Cost law: wall time proportional to dx^-p", ""]
    cl = study.get("cost_law", {})
    lines += _table(["case", "scheme", "p (time)", "p (cell updates)"],
                    [[c, s, v.get("p_time"), v.get("p_cell_updates")]
                     for c, per in cl.items() for s, v in per.items()])
    lines += ["", f"{h}# Cheapest setting meeting the tolerance (worst case over the cases)", ""]
    rows = []
    for m, v in study.get("cheapest", {}).items():
        st = v.get("setting")
        rows.append([m, v.get("tolerance"), st["scheme"] if st else "none",
                     _mm(st["dx_m"]) if st else "", st["wall_time_s"] if st else None,
                     st["error"] if st else None, st.get("worst_case") if st else v.get("note")])
    lines += _table(["metric", "tolerance", "scheme", "dx", "total wall [s]", "worst error",
                     "worst case"], rows)
    if study.get("effects"):
        lines += ["", f"{h}# The cost of each effect (paper grid, M = 0.5 kg, theta = 10 deg)", ""]
        lines += _table(["effect", "with", "without", "wall with [s]", "wall without [s]",
                         "ratio total", "ns/cell with", "ns/cell without", "ratio per cell",
                         "wet-grid kernel ratio", "note"],
                        [[e["effect"], e["with"], e["without"], e["wall_with_s"],
                          e["wall_without_s"], e["ratio_total"], e["ns_per_cell_with"],
                          e["ns_per_cell_without"], e["ratio_per_cell"], e.get("ratio_kernel"),
                          e["note"]]
                         for e in study["effects"]])
    return "\n".join(lines) + "\n"


def stability_study_markdown(study: dict, *, level: int = 2) -> str:
    """A Markdown section of a stability study (``StabilityStudy.as_dict`` or its JSON)."""
    h = "#" * level
    verdict = "all clean" if study.get("all_clean") else "NOT all clean"
    lines = [f"{h} Stability of hard cases: {verdict}", ""]
    lines += _table(["case", "status", "min depth [m]", "finite", "mass rel. error",
                     "wall time [s]", "clean", "what / problems"],
                    [[r["case"], r["status"], r.get("min_depth_m"), r.get("finite"),
                      r.get("mass_relative_error"), r.get("wall_time_s"),
                      "yes" if r.get("clean") else "NO",
                      r.get("problems") or r.get("why", "")] for r in study.get("rows", [])])
    return "\n".join(lines) + "\n"


__all__ = ["render_markdown", "cost_study_markdown", "stability_study_markdown"]
