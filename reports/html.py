"""A self-contained HTML page of a harness run: tables, and figures as base64 PNG.

Every string that comes from input data (experiment ids, material names, parameters,
claims, reasons) goes through :func:`html.escape`.
"""

from __future__ import annotations

import html
import math

_TIERS = ("verification", "reproduction", "validation")

_CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:1200px;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em 0;font-size:0.85em}
th,td{border:1px solid #ccc;padding:2px 6px;text-align:left;vertical-align:top}
th{background:#f0f0f0}
td.pass{background:#e3f6e3}td.fail{background:#fbe0e0}
td.notmeasured,td.notyet{background:#f3f3f3;color:#666}
figure{display:inline-block;margin:0.5em;vertical-align:top}
figcaption{font-size:0.8em;color:#444;max-width:520px}
img{max-width:560px}
.small{font-size:0.8em;color:#555}
"""


def esc(v) -> str:
    """Escape any value for HTML text and attributes."""
    if v is None:
        return ""
    if isinstance(v, float):
        return "" if not math.isfinite(v) else html.escape(f"{v:.4g}")
    return html.escape(str(v), quote=True)


def _table(head, rows, verdict_col=None) -> str:
    out = ["<table><tr>" + "".join(f"<th>{esc(h)}</th>" for h in head) + "</tr>"]
    for r in rows:
        cells = []
        for i, c in enumerate(r):
            cls = ""
            if i == verdict_col:
                cls = f' class="{str(c).replace(" ", "")}"'
            cells.append(f"<td{cls}>{esc(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _figures(figs) -> str:
    return "\n".join(
        f'<figure><img alt="{esc(cap)}" src="data:image/png;base64,{b64}">'
        f"<figcaption>{esc(cap)}</figcaption></figure>" for cap, b64 in figs)


def render_html(result, figures=None, *, title="slumplab validate", meta=None) -> str:
    """The report page.

    Parameters
    ----------
    result : validation.harness.HarnessResult
    figures : dict of str to list of (caption, base64 PNG)
        Keyed by section: ``deposits``, ``profiles``, ``fronts``, ``trends``, ``scaling``,
        ``heatmap``.
    meta : dict, optional
        Extra ``{label: value}`` lines for the header.
    """
    figures = figures or {}
    meta = meta or {}
    s = result.summary
    p = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{esc(title)}</title>"
         f"<style>{_CSS}</style></head><body>", f"<h1>{esc(title)}</h1>"]
    c = result.cache
    info = [("Resolution", result.resolution.describe()),
            ("Gate", f"{result.gate} - exit code {result.exit_code}"),
            ("Tolerances", result.tolerance_source), ("Parameter sets", result.selection),
            ("Store", result.store),
            ("Runs", f"{c.get('runs')} ({c.get('hits')} from the cache, {c.get('writes')} computed), "
                     f"{result.timing.get('total_s', 0):.1f} s")]
    info += list(meta.items())
    p.append("<ul>" + "".join(f"<li><b>{esc(k)}:</b> {esc(v)}</li>" for k, v in info) + "</ul>")
    p.append("<h2>Summary</h2>")
    p.append(_table(["tier", "pass", "fail", "not measured", "not yet", "gated", "gated fail"],
                    [[t, s[t]["pass"], s[t]["fail"], s[t]["not measured"], s[t]["not yet"],
                      s[t]["gated"], s[t]["gated_fail"]] for t in _TIERS]))
    p.append("<p class='small'>'not measured' and 'not yet' are never a pass and never gate.</p>")
    head = ["case", "metric", "predicted", "reference", "error", "tolerance", "verdict", "reason"]
    for tier in ("verification", "reproduction"):
        p.append(f"<h2>{esc(tier.capitalize())}</h2>")
        p.append(_table(head, [[r.case_id, r.metric, r.predicted, r.measured, r.error,
                                r.tolerance, r.verdict, r.reason]
                               for r in result.rows if r.tier == tier], verdict_col=6))
        if tier == "reproduction":
            if result.scaling_fits:
                p.append(_table(["Section V scaling", "fitted exponent", "prefactor", "runs",
                                 "paper"],
                                [[k, v.get("exponent"), v.get("prefactor"), v.get("n"),
                                  v.get("paper")] for k, v in result.scaling_fits.items()]))
            p.append(_figures(figures.get("trends", []) + figures.get("scaling", [])))
    p.append("<h2>Validation</h2>")
    val = [r for r in result.rows if r.tier == "validation"]
    p.append(f"<p>{len(val)} comparisons over {len(result.cases)} cases.</p>")
    p.append(_figures(figures.get("heatmap", [])))
    for sec, name in (("deposits", "Deposits over the measured perimeter"),
                      ("profiles", "Centre-line profiles against the pin depths"),
                      ("fronts", "Front position against time")):
        if figures.get(sec):
            p.append(f"<h3>{esc(name)}</h3>")
            p.append(_figures(figures[sec]))
    p.append("<h3>All validation comparisons</h3>")
    p.append(_table(["case", "experiment", "friction", "params", "metric", "predicted",
                     "measured", "error", "tolerance", "verdict", "gated", "reason"],
                    [[r.case_id, r.experiment_id, r.friction, r.params, r.metric, r.predicted,
                      r.measured, r.error, r.tolerance, r.verdict, "yes" if r.gated else "no",
                      r.reason] for r in val], verdict_col=9))
    if result.edge_summary:
        p.append("<h3>Edge threshold sensitivity</h3><p class='small'>Relative change of each "
                 "model metric against the default edge (one grain diameter), over all cases.</p>")
        p.append(_table(["threshold", "metric", "cases", "median change", "largest |change|"],
                        [[e["threshold"], e["metric"], e["n"], f"{e['median_change']:+.1%}",
                          f"{e['max_abs_change']:.1%}"] for e in result.edge_summary]))
    if result.claims:
        p.append("<h2>The paper's stated comparisons beside ours</h2>")
        p.append(_table(["claim", "section", "figure", "metric", "model", "parameters", "scope",
                         "paper says", "ours", "quote"],
                        [[c["claim_id"], c["section"], c["figure"], c["metric"],
                          c["friction_model"], c["parameters"], c["scope"], c["stated"],
                          c["ours"], c["quote"]] for c in result.claims]))
    p.append("</body></html>")
    return "\n".join(p)


def study_tables_html(cost=None, stability=None) -> str:
    """HTML fragment with the tables of a cost and/or a stability study (their JSON dicts),
    for inclusion in a report page; empty string when neither is given."""
    out = []
    if cost:
        out.append("<h2>Accuracy against cost</h2>")
        cheap = []
        for m, v in cost.get("cheapest", {}).items():
            st = v.get("setting") or {}
            cheap.append([m, v.get("tolerance"), st.get("scheme", "none"),
                          st.get("dx_m"), st.get("wall_time_s"), st.get("error")])
        out.append(_table(["metric", "tolerance", "scheme", "dx [m]", "total wall [s]",
                           "worst error"], cheap))
        oo = cost.get("observed_order", {})
        metrics = sorted({m for v in oo.values() for m in v})
        out.append(_table(["case (observed order)", *metrics],
                          [[c, *[v.get(m) for m in metrics]] for c, v in oo.items()]))
        if cost.get("effects"):
            out.append(_table(["effect", "with", "without", "ratio total", "ratio per cell"],
                              [[e["effect"], e["with"], e["without"], e["ratio_total"],
                                e["ratio_per_cell"]] for e in cost["effects"]]))
    if stability:
        verdict = "all clean" if stability.get("all_clean") else "NOT all clean"
        out.append(f"<h2>Stability of hard cases: {esc(verdict)}</h2>")
        out.append(_table(["case", "status", "min depth [m]", "finite", "mass rel. error",
                           "wall time [s]", "clean"],
                          [[r["case"], r["status"], r.get("min_depth_m"), r.get("finite"),
                            r.get("mass_relative_error"), r.get("wall_time_s"),
                            "pass" if r.get("clean") else "fail"]
                           for r in stability.get("rows", [])], verdict_col=6))
    return "\n".join(out)


__all__ = ["render_html", "esc", "study_tables_html"]
