"""What each physical effect and output option costs (part of the cost study).

:func:`effect_costs` times one of the paper's releases with and without each effect (slope
term, mu(I) friction, shape factors, front tracking, snapshots, the active window) and
reports the ratios; :func:`validation.studies.cost.run_cost_study` calls it.
"""

from __future__ import annotations

import math

from slumplab.model import paper
from slumplab.model import Coulomb, MuI, Outputs, Scene, compile_kernels, cylinder_height, \
    paper_scene, simulate


def effect_scenes(dx: float = 2.5e-3) -> tuple[Scene, list[dict]]:
    """The effect-cost case and its variants.

    The base case is the paper's grid (800 x 480 at 2.5 mm), M = 0.5 kg, theta = 10 deg,
    Coulomb 30 deg.  Each entry names an effect, the scene *with* it and the scene *without*.
    """
    h0 = cylinder_height(0.5, paper.BULK_DENSITY, paper.R0)
    nx, ny = int(round(paper.PLANE_LENGTH / dx)), int(round(paper.PLANE_WIDTH / dx))
    base = paper_scene(h0, math.radians(10.0), Coulomb(math.radians(30.0)), r0=paper.R0, dx=dx,
                       nx=nx, ny=ny)
    snaps = tuple(round(0.025 * k, 6) for k in range(1, 11))
    return base, [
        {"effect": "slope term", "with": "theta = 10 deg", "without": "theta = 0",
         "scene_with": base, "scene_without": base.with_(slope=0.0),
         "note": "physics-changing (different flow and run length): compare the time per "
                 "cell update"},
        {"effect": "mu(I) friction", "with": "mu(I) 24/30 deg", "without": "Coulomb 30 deg",
         "scene_with": base.with_(friction=MuI(math.radians(24.0), math.radians(30.0))),
         "scene_without": base,
         "note": "physics-changing: compare the time per cell update"},
        {"effect": "shape factors", "with": "Gamma = 1.25", "without": "Gamma = 1",
         "scene_with": base.with_(gamma=(1.25, 1.25, 1.25)), "scene_without": base,
         "note": "physics-changing (wave speeds change): compare the time per cell update"},
        {"effect": "front tracking", "with": "front series on", "without": "off",
         "scene_with": base.with_(outputs=Outputs(front=True)), "scene_without": base,
         "note": "same physics: total times compare directly"},
        {"effect": "snapshots", "with": f"{len(snaps)} snapshots", "without": "none",
         "scene_with": base.with_(outputs=Outputs(snapshot_times=snaps)),
         "scene_without": base, "note": "same physics: total times compare directly"},
        {"effect": "active window", "with": "active window", "without": "whole grid stepped",
         "scene_with": base, "scene_without": base.with_(active_window=False),
         "note": "same physics: a ratio below 1 is the window's saving"},
    ]


#: Effects that change the physics: their kernel cost is also measured on a fully wet grid.
WET_KERNEL_EFFECTS = ("slope term", "mu(I) friction", "shape factors")

#: Steps of the fully wet kernel measurement.
WET_STEPS = 100


def _wet_moving(scene: Scene):
    """The scene on a 1 mm film everywhere, all of it sliding down-slope at 1 m/s, whole grid
    stepped for :data:`WET_STEPS` steps: (scene, initial state)."""
    from slumplab.model.initial import initial_state

    sc = scene.with_(film_depth=1e-3, plane="bounded", max_steps=WET_STEPS, stop_on_arrest=False,
                     stop_on_outflow=False, active_window=False, outputs=Outputs())
    h, hu, hv = initial_state(sc)
    return sc, (h, h * 1.0, hv)


def effect_costs(dx: float = 2.5e-3, rounds: int = 3, progress=None) -> list[dict]:
    """Time with and without each effect on one case, as ratios measured in one run.

    Two measures for the physics-changing effects (slope, mu(I), Gamma): the time per cell
    update of the case itself (its flow and the share of dry cells differ with the effect),
    and the *kernel* cost per cell update on the same scene over a 1 mm film everywhere,
    all of it sliding at 1 m/s, the whole grid stepped for 100 steps — the same work with
    and without the effect, the honest comparison of what the effect costs.

    Every scene is compiled first; then ``rounds`` rounds run each distinct scene once, in
    turn (so drift of a shared machine hits all alike), and the fastest loop time per scene
    is kept.

    Returns
    -------
    list of dict
        One per effect: ``effect, with, without, wall_with_s, wall_without_s, ratio_total,
        ns_per_cell_with, ns_per_cell_without, ratio_per_cell, kernel_ns_per_cell_with,
        kernel_ns_per_cell_without, ratio_kernel (fully wet sliding grid, physics-changing
        effects only, else None), cell_updates_with,
        cell_updates_without, steps_with, steps_without, note``.
    """
    say = progress or (lambda s: None)
    _, variants = effect_scenes(dx)
    scenes = []
    for v in variants:
        for k in ("scene_with", "scene_without"):
            if not any(v[k] == s for s in scenes):
                scenes.append(v[k])
    # the fully wet, moving grid of each physics-changing variant: the same work per cell
    # with and without the effect (kernel cost per cell update, nothing else differs)
    wet = {}
    for v in variants:
        if v["effect"] in WET_KERNEL_EFFECTS:
            for k in ("scene_with", "scene_without"):
                i = next(j for j, s in enumerate(scenes) if s == v[k])
                wet[i] = _wet_moving(v[k])
    for s in scenes:
        compile_kernels(s)
        simulate(s.with_(max_steps=3))  # warm-up: the first call of a loaded kernel
    best = [math.inf] * len(scenes)
    best_wet = {i: math.inf for i in wet}
    stats = [None] * len(scenes)
    wet_cells = {}
    for r in range(max(1, rounds)):
        for i, s in enumerate(scenes):
            res = simulate(s)
            best[i] = min(best[i], res.wall_time)
            stats[i] = (int(res.cell_updates), int(res.steps), res.status)
            if i in wet:
                scene_w, init = wet[i]
                rw = simulate(scene_w, initial=init)
                best_wet[i] = min(best_wet[i], rw.wall_time)
                wet_cells[i] = int(rw.cell_updates)
        say(f"effects: round {r + 1}/{rounds} done")
    out = []
    for v in variants:
        iw = next(i for i, s in enumerate(scenes) if s == v["scene_with"])
        io = next(i for i, s in enumerate(scenes) if s == v["scene_without"])
        cw, co = stats[iw][0], stats[io][0]
        nw, no = best[iw] / cw * 1e9, best[io] / co * 1e9
        physics = v["effect"] in WET_KERNEL_EFFECTS
        kw = best_wet[iw] / wet_cells[iw] * 1e9 if physics else None
        ko = best_wet[io] / wet_cells[io] * 1e9 if physics else None
        out.append({
            "effect": v["effect"], "with": v["with"], "without": v["without"],
            "wall_with_s": best[iw], "wall_without_s": best[io],
            "ratio_total": best[iw] / best[io],
            "ns_per_cell_with": nw, "ns_per_cell_without": no, "ratio_per_cell": nw / no,
            "kernel_ns_per_cell_with": kw, "kernel_ns_per_cell_without": ko,
            "ratio_kernel": kw / ko if kw and ko else None,
            "cell_updates_with": cw, "cell_updates_without": co,
            "steps_with": stats[iw][1], "steps_without": stats[io][1],
            "status_with": stats[iw][2], "status_without": stats[io][2],
            "note": v["note"],
        })
    return out


__all__ = ["effect_scenes", "effect_costs", "WET_KERNEL_EFFECTS", "WET_STEPS"]
