"""``simulate(scene) -> SimulationResult``: time stepping around the compiled kernels.

The solver owns the time loop's bookkeeping (status, snapshots, front series, mass budget,
timing); the kernels in :mod:`model.kernels` own the arithmetic.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numba
import numpy as np

from slumplab._version import __version__
from .arrest import no_arrest_reason
from .initial import initial_state_within, release_extent
from .kernels import stepper as ks
from .scene import Box, Coulomb, Frictionless, MuI, Outputs, PouliquenForterre, Scene
from .threads import current_threads, numba_threads, set_numba_threads

# numba's OpenMP threads wait at the end of every parallel step.  GNU OpenMP spins there by
# default, which on a machine whose cores other processes hold makes a threaded run
# several times slower than one thread; waiting passively (asleep) keeps two threads at
# least as fast as one.  It must be set before the OpenMP runtime starts (numba's first
# parallel kernel); a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: Run statuses.
ARRESTED = "arrested"
TIME_LIMIT = "time_limit"
OUTFLOW = "outflow"
FAILED = "failed"
MAX_STEPS = "max_steps"
DOMAIN_LIMIT = "domain_limit"
STATUSES = (ARRESTED, TIME_LIMIT, OUTFLOW, FAILED, MAX_STEPS, DOMAIN_LIMIT)

#: On an open plane the grid grows as soon as material comes within this many cells of an
#: edge [cells].  Material moves at most one cell per stage (two per second-order step) and
#: the edge rows only enter a flux once they are wet, so the edges never act: the run is
#: the one an unbounded grid would give, cell for cell.
GROW_MARGIN = 8

#: Windows of fewer cells than this are stepped on one thread: handing half a step to a
#: second thread costs a wake-up of that thread per step (it waits asleep, see
#: OMP_WAIT_POLICY below), and more when another process holds its core; below this size
#: that costs more than the second thread saves (the paper's grid at 2.5 mm stays below
#: it, fine grids and wet planes go above).  The window only grows, so a run switches at
#: most once.
SERIAL_CELLS = 40000

#: Shape factors apply where the layer is deeper than this fraction of the release height
#: (plug flow, Gamma = 1, at the thin front; see model.kernels.faces.face).
THIN_FRACTION = 1e-2

_DESCRIPTIONS = {
    ARRESTED: "arrested: every cell at rest and no depth changed in the last step",
    TIME_LIMIT: "not arrested: the scene's time limit was reached",
    OUTFLOW: "mass left the domain (a bounded plane's edge)",
    MAX_STEPS: "not arrested: the step limit was reached",
}


@dataclass
class SimulationResult:
    """What one run produced.

    Attributes
    ----------
    scene : Scene
        The scene that was run.
    h, hu, hv : numpy.ndarray
        Final depth [m] and momenta [m^2 s^-1] on the final grid: the scene's ``(nx, ny)``,
        or larger where an open plane's grid grew (see ``offset``, ``x`` and ``y``).
    status : str
        One of "arrested", "time_limit", "outflow" (bounded plane), "failed", "max_steps",
        "domain_limit" (an open plane's grid would have outgrown ``scene.max_cells``; the
        material is all still on the grid).
    reason : str
        A sentence explaining the status (for "failed": the step and the cell).
    time : float
        Simulated time at the end [s].
    arrest_time : float or None
        Time at which everything came to rest [s] (None unless arrested).
    steps : int
        Number of time steps taken.
    volume_initial, volume_final, volume_outflow : float
        Volume budget [m^3]: released, left in the domain, and out through its edges.
    front : numpy.ndarray or None
        Shape ``(n, 2)``: time [s] and down-slope front position from the release axis [m]
        along the centre line, when the scene asked for it.
    snapshots : list of (float, numpy.ndarray)
        (time [s], depth field [m]) pairs, when asked for, each on the final grid.
    wall_time : float
        Wall-clock time of the time loop [s] (compilation excluded, see ``compile_time``).
    compile_time : float
        Wall-clock time spent compiling or loading the kernels in this call [s].
    cell_updates : int
        Number of cell updates performed (cells stepped, summed over steps).
    window : tuple of int
        Final active window (i0, i1, j0, j1) on the final grid.
    offset : tuple of int
        Cells the grid grew by on its low-x and low-y sides: the scene's cell ``(i, j)`` is
        cell ``(i + offset[0], j + offset[1])`` of the final grid ((0, 0) on a bounded plane).
    grid_growths : int
        How many times the open plane's grid grew.
    failure : dict or None
        For a failed run: {"step", "i", "j", "x_m", "y_m", "depth"}.
    solver_version : str
        Version of the solver that produced the result.
    steps_redone : int
        Steps repeated with a smaller dt because the face signal speeds exceeded the
        estimate the first dt was based on (counted in ``cell_updates``).
    """

    scene: Scene
    h: np.ndarray
    hu: np.ndarray
    hv: np.ndarray
    status: str
    reason: str
    time: float
    arrest_time: float | None
    steps: int
    volume_initial: float
    volume_final: float
    volume_outflow: float
    front: np.ndarray | None = None
    snapshots: list = field(default_factory=list)
    wall_time: float = 0.0
    compile_time: float = 0.0
    cell_updates: int = 0
    window: tuple = (0, 0, 0, 0)
    failure: dict | None = None
    solver_version: str = __version__
    steps_redone: int = 0
    offset: tuple = (0, 0)
    grid_growths: int = 0

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates of the final grid relative to the release axis [m]."""
        s = self.scene
        return (np.arange(self.h.shape[0]) - self.offset[0] + 0.5) * s.dx - s.origin[0]

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates of the final grid relative to the release axis [m]."""
        s = self.scene
        return (np.arange(self.h.shape[1]) - self.offset[1] + 0.5) * s.dx - s.origin[1]

    @property
    def mass_relative_error(self) -> float:
        """(final + outflow - initial) / initial volume [-]."""
        return (self.volume_final + self.volume_outflow - self.volume_initial) / self.volume_initial

    @property
    def edge_contact(self) -> bool:
        """True if material reached a cell on the grid's edge (never on an open plane)."""
        h = self.h
        return bool(h[0].any() or h[-1].any() or h[:, 0].any() or h[:, -1].any())

    @property
    def cells_per_step(self) -> float:
        """Average number of cells stepped per step."""
        return self.cell_updates / self.steps if self.steps else 0.0

    def to_xarray(self, *, snapshots: bool = True, front: bool = True):
        """This result as an :class:`xarray.Dataset` (see :func:`model.export.to_xarray`)."""
        from .export import to_xarray

        return to_xarray(self, snapshots=snapshots, front=front)


def kernel_flags(scene: Scene) -> tuple[int, bool, bool, int]:
    """The compile-time specialisation a scene calls for: (friction, gamma, hllc, order).

    A frictionless scene runs the Coulomb kernel (with mu = 0), and the Coulomb kernel takes
    shape factors at run time, so ``gamma`` is True only for mu(I) or Pouliquen-Forterre with
    some shape factor other than 1: the effects that cost run time when compiled in are specialised, the
    others are not (the same bits as fully specialised kernels; see docs/performance.md).
    """
    fr = scene.friction
    if isinstance(fr, (Frictionless, Coulomb)):
        return (ks.COULOMB, False, scene.scheme == "hllc", scene.order)
    if isinstance(fr, MuI):
        return (ks.MU_I, any(g != 1.0 for g in scene.gamma), scene.scheme == "hllc",
                scene.order)
    if isinstance(fr, PouliquenForterre):
        return (ks.POULIQUEN, any(g != 1.0 for g in scene.gamma), scene.scheme == "hllc",
                scene.order)
    raise TypeError(fr)  # pragma: no cover - Scene validates


def variant_name(flags: tuple[int, bool, bool, int]) -> str:
    """A readable name of a kernel variant, e.g. ``"coulomb-hllc-o1"``, ``"mui-gamma-hll-o2"``,
    ``"pf-hllc-o2"``."""
    kind, gamma, hllc, order = flags
    law = {ks.COULOMB: "coulomb", ks.MU_I: "mui", ks.POULIQUEN: "pf"}[kind]
    return f"{law}{'-gamma' if gamma else ''}-{'hllc' if hllc else 'hll'}-o{order}"


def kernel_parameters(scene: Scene) -> np.ndarray:
    """The float parameter vector the kernels read (SI units)."""
    p = np.zeros(ks.N_PARAMS)
    fr = scene.friction
    p[ks.P_DX] = scene.dx
    p[ks.P_GP] = scene.g * math.cos(scene.slope)
    p[ks.P_GSIN] = scene.g * math.sin(scene.slope)
    p[ks.P_TAN] = math.tan(scene.slope)
    if isinstance(fr, Coulomb):
        p[ks.P_MU] = fr.mu
        p[ks.P_MU2] = fr.mu
    elif isinstance(fr, MuI):
        p[ks.P_MU] = fr.mu_s
        p[ks.P_MU2] = fr.mu_2
        p[ks.P_I0] = fr.I0
    elif isinstance(fr, PouliquenForterre):
        p[ks.P_MU] = fr.mu_1
        p[ks.P_MU2] = fr.mu_2
        p[ks.P_MU3] = fr.mu_3
        p[ks.P_DMU] = fr.mu_2 - fr.mu_1
        p[ks.P_L] = fr.L
        p[ks.P_BETA] = fr.beta
        p[ks.P_GEXP] = fr.gamma
    p[ks.P_D] = scene.grain_diameter
    p[ks.P_HDRY] = scene.h_dry
    p[ks.P_G1], p[ks.P_G2], p[ks.P_G3] = scene.gamma
    p[ks.P_CFL] = scene.cfl
    p[ks.P_HTHIN] = THIN_FRACTION * scene.h_ref
    # outflow that stops a run: more than round-off of the released volume
    p[ks.P_OUT_TOL] = 1e-13 * scene.h_ref * scene.dx * scene.dx
    return p


def compile_kernels(scene: Scene) -> float:
    """Compile (or load from the on-disk cache) the kernels a scene needs.

    Returns
    -------
    float
        Wall-clock seconds it took.
    """
    t0 = time.perf_counter()
    # a tiny run of the same variant compiles every function with the real argument types
    tiny = scene.with_(nx=4, ny=4, releases=(Box(0.0, 4 * scene.dx, 0.0, 4 * scene.dx, 1e-3),),
                       film_depth=0.0, t_max=1e-3, max_steps=2, stop_on_outflow=False,
                       plane="bounded", max_cells=16, outputs=Outputs())
    _run(tiny, None, compile_only=True)
    return time.perf_counter() - t0


def compile_variants(scenes, processes: int | None = None,
                     initializer=None) -> dict[str, float]:
    """Compile every kernel variant a set of scenes needs, once, before running them.

    Each distinct variant (:func:`kernel_flags`) is compiled in a process of its own,
    ``processes`` at a time (default: the number of CPUs), and written to numba's on-disk
    cache, so that the processes that run the scenes afterwards only load it.  A variant
    already in the cache is loaded, which takes well under a second.

    Parameters
    ----------
    scenes : iterable of Scene
    processes : int, optional
        Variants compiled at once; 1 compiles them one after another in this process.
    initializer : callable, optional
        Run first in each compiling process (e.g. to make it end with its parent: the
        sweep engine passes its pool workers' initializer, so a killed ``validate`` leaves
        no compiling process behind).

    Returns
    -------
    dict of str to float
        Wall-clock seconds per variant (:func:`variant_name`), compile or load.
    """
    reps: dict = {}
    for sc in scenes:
        reps.setdefault(kernel_flags(sc), sc)
    if not reps:
        return {}
    import os

    n = min(len(reps), max(1, processes or os.cpu_count() or 1))
    names = [variant_name(f) for f in reps]
    if n == 1:
        return {name: compile_kernels(sc) for name, sc in zip(names, reps.values())}
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=initializer) as pool:
        return dict(zip(names, pool.map(compile_kernels, reps.values())))


def _window(h: np.ndarray, scene: Scene, within=None) -> np.ndarray:
    """The first window (i0, i1, j0, j1): the wet cells' bounding box and ``order`` cells
    around it, or the whole grid without an active window.  ``within`` (i0, i1, j0, j1),
    if given, is a block outside which ``h`` is 0: only that block is searched."""
    nx, ny = h.shape
    if not scene.active_window:
        return np.array([0, nx, 0, ny], dtype=np.int64)
    i0, i1, j0, j1 = within if within is not None else (0, nx, 0, ny)
    inner = h[i0:i1, j0:j1]
    wet_i = i0 + np.flatnonzero(inner.any(axis=1))
    wet_j = j0 + np.flatnonzero(inner.any(axis=0))
    if wet_i.size == 0:
        return np.array([0, 1, 0, 1], dtype=np.int64)
    m = scene.order  # material moves at most one cell per stage
    return np.array(
        [max(wet_i[0] - m, 0), min(wet_i[-1] + 1 + m, nx), max(wet_j[0] - m, 0),
         min(wet_j[-1] + 1 + m, ny)],
        dtype=np.int64,
    )


def _initial_pad(scene: Scene) -> int:
    """Cells to add on every side of an open plane's initial grid so that the releases lie
    at least :data:`GROW_MARGIN` cells inside it (0 when they already do).  The same on all
    sides: a release centred on the grid stays centred, a square grid stays square."""
    i_lo, i_hi, j_lo, j_hi = release_extent(scene)
    m = GROW_MARGIN
    return max(0, m - i_lo, i_hi + m - (scene.nx - 1), m - j_lo, j_hi + m - (scene.ny - 1))


def _grow_sides(h: np.ndarray, win: np.ndarray) -> tuple[int, int, int, int]:
    """Cells to add on the (low x, high x, low y, high y) sides of an open plane's grid.

    A side within :data:`GROW_MARGIN` cells of material grows by half the grid's length
    along that axis (at least four margins), so that n cells of travel cost O(log n) copies;
    the amount depends only on the axis, so a symmetric flow keeps its symmetry.  The
    material lies in the window ``win`` (i0, i1, j0, j1), the only cells searched.
    """
    nx, ny = h.shape
    inner = h[win[0]:win[1], win[2]:win[3]]
    rows = win[0] + np.flatnonzero(inner.any(axis=1))
    if rows.size == 0:
        return 0, 0, 0, 0
    cols = win[2] + np.flatnonzero(inner.any(axis=0))
    m = GROW_MARGIN
    gx = max(4 * m, nx // 2)
    gy = max(4 * m, ny // 2)
    return (gx * int(rows[0] < m), gx * int(rows[-1] >= nx - m), gy * int(cols[0] < m),
            gy * int(cols[-1] >= ny - m))


def _embed(a: np.ndarray, shape: tuple, at: tuple) -> np.ndarray:
    """``a`` copied into zeros of ``shape`` with its cell (0, 0) at ``at``."""
    out = np.zeros(shape)
    out[at[0]:at[0] + a.shape[0], at[1]:at[1] + a.shape[1]] = a
    return out


#: Steps between two calls of a run's ``progress`` callback (the compiled loop returns to
#: Python that often; the state it continues from is the one it stopped at, so the result
#: is the same with or without a callback).
PROGRESS_STEPS = 500


def simulate(scene: Scene, initial: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
             progress=None) -> SimulationResult:
    """Run a scene from its release (or from a given state) until it ends.

    Parameters
    ----------
    scene : Scene
        What to simulate.
    initial : tuple of numpy.ndarray, optional
        ``(h [m], hu, hv [m^2 s^-1])`` of shape ``(nx, ny)`` to start from instead of the
        scene's releases (e.g. to continue an arrested deposit).
    progress : callable, optional
        Called as ``progress(t, t_max, steps)`` (times in s) every :data:`PROGRESS_STEPS`
        steps or so, e.g. to show a long run's progress.

    Returns
    -------
    SimulationResult
        The final fields, status and budgets.  A NaN or a negative depth ends the run with
        status "failed", naming the step and the cell; it is never returned silently.  On
        an open plane the grid grows whenever material comes near an edge (exactly: the
        state is copied, cell for cell, into a larger grid); a grid that would outgrow
        ``scene.max_cells`` ends the run with status "domain_limit", never a crash.
    """
    return _run(scene, initial, progress=progress)


def _run(scene: Scene, initial, compile_only: bool = False, progress=None) -> SimulationResult:
    t_compile = time.perf_counter()
    run, max_speed = ks.get_kernels(*kernel_flags(scene))
    p = kernel_parameters(scene)
    open_plane = scene.plane == "open"
    margin = GROW_MARGIN if open_plane else 0
    if initial is None:
        pad = _initial_pad(scene) if open_plane else 0
        h, hu, hv, within = initial_state_within(scene, pad)
    else:
        pad, within = 0, None
        h, hu, hv = (np.ascontiguousarray(a, dtype=np.float64).copy() for a in initial)
        if h.shape != (scene.nx, scene.ny) or hu.shape != h.shape or hv.shape != h.shape:
            raise ValueError(f"initial state must have shape {(scene.nx, scene.ny)}")
    # an open plane grows up to max_cells, never below the grid the scene asked for
    max_cells = max(scene.max_cells, scene.nx * scene.ny)
    if h.size > max_cells:
        raise ValueError(f"the releases need a grid of {h.shape[0]} x {h.shape[1]} cells, "
                         f"over max_cells = {scene.max_cells}")
    win = _window(h, scene, within)
    # momentum of cells below the dry threshold is zero by definition (the releases put
    # none outside the window, where the depth is 0; a given state may have some anywhere)
    if initial is None:
        block = (slice(win[0], win[1]), slice(win[2], win[3]))
    else:
        block = (slice(None), slice(None))
    dry = h[block] < scene.h_dry
    hu[block][dry] = 0.0
    hv[block][dry] = 0.0
    cell_area = scene.dx * scene.dx
    volume_initial = float(h.sum()) * cell_area
    off = [pad, pad]
    # the step writes every cell of the window and reads none outside it that is not 0:
    # the second state starts as zeros
    hn, hun, hvn = np.zeros(h.shape), np.zeros(h.shape), np.zeros(h.shape)
    full_window = not scene.active_window
    amax = max_speed(h, hu, hv, p, win)
    compile_time = time.perf_counter() - t_compile

    want_front = scene.outputs.front
    front = np.empty((4096 if want_front else 0, 2))
    nfront = 0
    snap_times = sorted(t for t in scene.outputs.snapshot_times if 0 <= t <= scene.t_max)
    snapshots = []
    t = 0.0
    steps = 0
    cell_updates = 0
    steps_redone = 0
    growths = 0
    outflow = 0.0
    status = None
    failure = None
    arrest_time = None
    limit_reason = ""
    code = ks.RUN_GROW if open_plane else ks.RUN_T_END
    threads = current_threads()
    serial_below = SERIAL_CELLS if threads > 1 else 0
    t_wall = time.perf_counter()
    with numba_threads(1 if serial_below else threads):
        while status is None:
            if code == ks.RUN_GROW:
                sides = _grow_sides(h, win)
                shape = (h.shape[0] + sides[0] + sides[1], h.shape[1] + sides[2] + sides[3])
                if shape[0] * shape[1] > max_cells:
                    status = DOMAIN_LIMIT
                    limit_reason = (f"the open plane's grid would grow from {h.shape[0]} x "
                                    f"{h.shape[1]} to {shape[0]} x {shape[1]} cells, over "
                                    f"max_cells = {scene.max_cells} (raise Scene.max_cells; 48 "
                                    f"bytes per cell at order 1, 72 at order 2)")
                    break
                if shape != h.shape:
                    at = (sides[0], sides[2])
                    h, hu, hv = (_embed(a, shape, at) for a in (h, hu, hv))
                    off = [off[0] + at[0], off[1] + at[1]]
                    win += np.array([at[0], at[0], at[1], at[1]])
                    if full_window:
                        win[:] = (0, shape[0], 0, shape[1])
                    valid = front[:nfront, 1] >= 0
                    front[:nfront, 1][valid] += at[0]
                    growths += 1
                    hn, hun, hvn = np.zeros(shape), np.zeros(shape), np.zeros(shape)
            while snap_times and snap_times[0] <= t:
                snapshots.append((t, h.copy(), tuple(off)))
                snap_times.pop(0)
            t_end = snap_times[0] if snap_times else scene.t_max
            front_j = min(int(scene.origin[1] / scene.dx) + off[1], h.shape[1] - 1)
            step_limit = (scene.max_steps if progress is None
                          else min(scene.max_steps, steps + PROGRESS_STEPS))
            (code, h, hu, hv, hn, hun, hvn, t, amax, steps, cu, out, nfront, bad_i, bad_j,
             dt_last, redone) = run(
                h, hu, hv, hn, hun, hvn, win, full_window, t, t_end, amax, steps,
                step_limit, p, scene.stop_on_arrest, scene.stop_on_outflow, front_j,
                scene.front_threshold, front, nfront, current_threads(), serial_below,
                margin,
            )
            cell_updates += cu
            outflow += out
            steps_redone += redone
            if compile_only:
                compile_time = time.perf_counter() - t_compile
                break
            if code == ks.RUN_THREADS:
                set_numba_threads(threads)
                serial_below = 0
            elif code == ks.RUN_FRONT_FULL:
                front = np.concatenate([front, np.empty_like(front)])
            elif code == ks.RUN_ARRESTED:
                status = ARRESTED
                # the last step changed nothing: rest was reached at its start
                arrest_time = t - dt_last
            elif code == ks.RUN_OUTFLOW:
                status = OUTFLOW
            elif code == ks.RUN_FAILED:
                status = FAILED
                failure = {
                    "step": int(steps), "i": int(bad_i), "j": int(bad_j),
                    "x_m": float((bad_i - off[0] + 0.5) * scene.dx - scene.origin[0]),
                    "y_m": float((bad_j - off[1] + 0.5) * scene.dx - scene.origin[1]),
                    "depth": float(h[bad_i, bad_j]),
                }
            elif code == ks.RUN_MAX_STEPS and steps >= scene.max_steps:
                status = MAX_STEPS
            elif code == ks.RUN_MAX_STEPS:
                progress(t, scene.t_max, steps)
            elif code == ks.RUN_T_END and t >= scene.t_max:
                status = TIME_LIMIT
    wall = time.perf_counter() - t_wall
    if status == FAILED:
        reason = (f"failed: non-finite or negative state at step {failure['step']}, cell "
                  f"(i={failure['i']}, j={failure['j']}), x={failure['x_m']:.4g} m, "
                  f"y={failure['y_m']:.4g} m, depth={failure['depth']!r}")
    elif status is None:
        reason = "compiled"
    elif status == DOMAIN_LIMIT:
        reason = f"domain_limit: {limit_reason} at t = {t:.4g} s"
    else:
        reason = _DESCRIPTIONS[status]
        if status == TIME_LIMIT:
            why = no_arrest_reason(scene.slope, scene.friction)
            reason = (f"not arrested: material still moving at the scene's time limit t_max = "
                      f"{scene.t_max:.4g} s; "
                      + (why if why else "a longer t_max (simulate --t-max) lets it run on "
                         "to rest"))
        if status == OUTFLOW:
            reason += f" ({outflow:.3e} m^3 by t = {t:.4g} s)"
    front_out = None
    if want_front:
        front_out = front[:nfront].copy()
        valid = front_out[:, 1] >= 0
        front_out[valid, 1] = (front_out[valid, 1] - off[0] + 0.5) * scene.dx - scene.origin[0]
        front_out[~valid, 1] = np.nan
    while snap_times and snap_times[0] <= t:
        snapshots.append((t, h.copy(), tuple(off)))
        snap_times.pop(0)
    snapshots = [(ts, a if a.shape == h.shape else
                  _embed(a, h.shape, (off[0] - o[0], off[1] - o[1]))) for ts, a, o in snapshots]
    return SimulationResult(
        scene=scene, h=h, hu=hu, hv=hv, status=status or "compiled", reason=reason, time=t,
        arrest_time=arrest_time, steps=steps, volume_initial=volume_initial,
        volume_final=float(h.sum()) * cell_area, volume_outflow=outflow, front=front_out,
        snapshots=snapshots, wall_time=wall, compile_time=compile_time,
        cell_updates=cell_updates, window=tuple(int(w) for w in win), failure=failure,
        steps_redone=steps_redone, offset=tuple(off), grid_growths=growths,
    )
