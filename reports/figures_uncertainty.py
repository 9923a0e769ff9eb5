"""Figures of the uncertainty-aware verdicts (each takes an ``ax`` and returns it).

* :func:`error_bands`: per metric, E ± k u_val of every measured case against the tolerance;
* :func:`budget_bars`: the three standard uncertainties of each case side by side.
"""

from __future__ import annotations

import math

import numpy as np

from .figures import axes_or_new

_COLOURS = {"pass": "tab:green", "fail": "tab:red", "inconclusive": "tab:orange"}


def _signed(r) -> tuple[float, float]:
    """(E in the tolerance's measure, u_val in it) of a row dict or Row (u 0 if not stated)."""
    g = (lambda k: r.get(k) if isinstance(r, dict) else getattr(r, k))
    pred, meas, kind = g("predicted"), g("measured"), g("kind")
    u = g("u_val") or 0.0
    if kind == "relative":
        return (pred - meas) / abs(meas), u / abs(meas)
    if kind == "absolute":
        return pred - meas, u
    return pred, u


def error_bands(rows, *, metric: str, k: float = 2.0, ax=None, title: str | None = None):
    """E ± k u_val of each compared case of one metric, with the tolerance band.

    Parameters
    ----------
    rows : list of Row or dict
        Validation rows of one metric with a verdict in pass / fail / inconclusive.
    metric : str
    k : float
        Coverage factor (the band drawn is ``k u_val``).
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = axes_or_new(ax, figsize=(7, 3.5))
    g = (lambda r, key: r.get(key) if isinstance(r, dict) else getattr(r, key))
    rows = [r for r in rows if g(r, "verdict") in _COLOURS]
    kind = g(rows[0], "kind") if rows else "relative"
    for i, r in enumerate(rows):
        e, u = _signed(r)
        ku = k * u
        ax.errorbar([i], [e], yerr=[[ku], [ku]], fmt="o", capsize=3,
                    color=_COLOURS[g(r, "verdict")])
    if rows:
        tol = g(rows[0], "tolerance")
        if kind in ("relative", "absolute"):
            ax.axhspan(-tol, tol, color="0.9", zorder=0, label="tolerance")
            ax.axhline(0.0, color="0.5", lw=0.8)
        else:
            ax.axhline(tol, color="0.4", ls="--", label=f"{kind.replace('_', ' ')} {tol:.3g}")
        ax.set_xticks(range(len(rows)))
        ax.set_xticklabels([g(r, "case_id").split("/")[-1] for r in rows], rotation=60,
                           ha="right", fontsize=7)
        ax.legend(fontsize=7, loc="best")
    ylabel = {"relative": f"(S - D) / |D| of {metric}", "absolute": f"S - D of {metric}"}
    ax.set_ylabel(ylabel.get(kind, metric))
    ax.set_title(title or f"{metric}: E ± {k:g} u_val (green pass, red fail, orange "
                          "inconclusive)", fontsize=9)
    return ax


def budget_bars(labels, budgets, *, unit: str = "", ax=None, title: str | None = None):
    """Grouped bars of u_num, u_input and u_meas per case (missing terms not drawn).

    Parameters
    ----------
    labels : list of str
    budgets : list of dict
        ``{"u_num", "u_input", "u_meas"}`` each a float or None, in one unit.
    unit : str
        Axis label unit.
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = axes_or_new(ax, figsize=(7, 3.5))
    x = np.arange(len(labels))
    w = 0.27
    for j, (key, colour) in enumerate((("u_num", "tab:blue"), ("u_input", "tab:purple"),
                                       ("u_meas", "tab:gray"))):
        vals = [b.get(key) for b in budgets]
        v = np.array([math.nan if t is None else t for t in vals], dtype=float)
        ax.bar(x + (j - 1) * w, v, w, color=colour, label=key)
    ax.set_xticks(x)
    ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=7)
    ax.set_ylabel(f"standard uncertainty [{unit}]" if unit else "standard uncertainty")
    ax.legend(fontsize=7)
    ax.set_title(title or "uncertainty budget per case", fontsize=9)
    return ax


__all__ = ["error_bands", "budget_bars"]
