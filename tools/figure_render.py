"""Time rendering a batch of report-like figures: in this process, and in child processes.

usage: python tools/figure_render.py [--figures N] [--reps R] [--processes P]

A developer's benchmark, not part of the package or of the tests.  Each round draws ``N``
figures of two panels (a contour map of a 200 x 120 depth field and a line plot, the kinds
a validate report holds) and renders them three ways: in this process,
with :func:`slumplab.reports.figures.render_png_base64` on ``P`` spawned children (the
package's start method), and, for comparison only, on ``P`` forked children.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from slumplab.reports import figures as F

_FORKED: list = []


def _figures(n: int) -> list:
    rng = np.random.default_rng(0)
    x, y = np.linspace(0, 2, 200), np.linspace(-0.6, 0.6, 120)
    h = np.exp(-((x[:, None] - 1) ** 2 + y[None, :] ** 2) * 8)
    figs = []
    with F.style():
        for k in range(n):
            fig, axes = F.new_figure(ncols=2)
            axes[0].contour(x, y, h.T, levels=10)
            axes[1].plot(rng.random(50), rng.random(50), "o-")
            axes[1].set_title(f"figure {k}")
            figs.append(fig)
    return figs


def _render_forked(i: int) -> str:
    with F.style():
        return F.to_png_base64(_FORKED[i])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", type=int, default=24)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--processes", type=int, default=2)
    args = ap.parse_args(argv)
    global _FORKED
    for _ in range(args.reps):
        times = {}
        figs = _figures(args.figures)
        t0 = time.perf_counter()
        F.render_png_base64(figs, processes=1)
        times["here"] = time.perf_counter() - t0
        figs = _figures(args.figures)
        t0 = time.perf_counter()
        F.render_png_base64(figs, processes=args.processes)
        times["spawn"] = time.perf_counter() - t0
        if "fork" in multiprocessing.get_all_start_methods():
            _FORKED = _figures(args.figures)
            t0 = time.perf_counter()
            with ProcessPoolExecutor(args.processes,
                                     mp_context=multiprocessing.get_context("fork")) as pool:
                list(pool.map(_render_forked, range(len(_FORKED))))
            times["fork"] = time.perf_counter() - t0
        print(f"{args.figures} figures: " + ", ".join(f"{k} {v:.2f} s" for k, v in times.items()),
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
