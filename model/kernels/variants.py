"""Compile-time specialisation of the kernel functions (pure Python; no numerics here).

The kernel functions are written once, as plain Python *templates* that read their
compile-time switches (friction law, shape factors, Riemann solver, order) as module
globals.  :func:`specialise` clones every template of a variant with one globals
namespace in which the switches have the variant's values and every template name is
bound to that variant's compiled clone.  numba treats a global as a compile-time
constant, so each function's dead branches are pruned *before* its callees are inlined
into it (``inline="always"`` works on numba's IR, callee by callee).  With the switches
passed as arguments instead, every call site inlined the whole callee, both branches of
every switch, and only LLVM removed the dead ones: the same machine code, several times
the compile time.
"""

from __future__ import annotations

import builtins
import types
from types import SimpleNamespace

from numba import njit

#: The compile-time switches a template may read, with the value a clone must give each.
SWITCHES = ("FRIC", "HOLD", "GAM", "PLUG", "HLLC", "ORDER", "HANCOCK")


def template(registry: dict):
    """Decorator: record a kernel template in a module's ``registry`` (name -> function).

    The function itself is returned unchanged (it is never compiled as it stands).
    """

    def record(fn):
        registry[fn.__name__] = fn
        return fn

    return record


def specialise(templates: dict, switches: dict, tag: str, jit_options: dict | None = None,
               bind: dict | None = None):
    """Compile-ready clones of ``templates`` for one set of ``switches``.

    Parameters
    ----------
    templates : dict of str to function
        The templates, by name; together they must include every template they call.
    switches : dict of str to bool or int
        A value for each name in :data:`SWITCHES` the templates read.
    tag : str
        The variant's name, appended to every clone's name: numba's on-disk cache keys a
        function on its qualified name and code, not on its globals, so two variants must
        never share a name.
    jit_options : dict of str to dict, optional
        numba options per template name; a template without an entry is compiled with
        ``inline="always"`` (inlined into its caller, never called on its own).
    bind : dict of str to dispatcher, optional
        Further globals of the clones, bound to compiled functions made elsewhere (e.g. a
        clone of other templates, with other switches); they replace the kernel modules'
        own binding of the name.

    Returns
    -------
    types.SimpleNamespace
        The compiled dispatchers, by template name.
    """
    unknown = set(switches) - set(SWITCHES)
    if unknown:
        raise ValueError(f"unknown kernel switches: {sorted(unknown)}")
    jit_options = jit_options or {}
    bind = bind or {}
    namespace: dict = {}
    for fn in templates.values():
        for name, value in fn.__globals__.items():
            if name in templates or name in SWITCHES or name in bind or name.startswith("__"):
                continue
            if namespace.setdefault(name, value) is not value:
                raise ValueError(f"kernel modules bind the global {name!r} differently")
    namespace.update(switches)
    namespace.update(bind)
    namespace["__builtins__"] = builtins
    out = {}
    for name, fn in templates.items():
        clone = types.FunctionType(fn.__code__, namespace, f"{name}_{tag}", fn.__defaults__,
                                   fn.__closure__)
        clone.__qualname__ = f"{fn.__qualname__}_{tag}"
        clone.__module__ = fn.__module__
        clone.__doc__ = fn.__doc__
        options = jit_options.get(name, {"inline": "always"})
        out[name] = njit(error_model="numpy", **options)(clone)
    # bound after compiling the dispatchers: globals are read when a caller compiles
    namespace.update(out)
    return SimpleNamespace(**out)
