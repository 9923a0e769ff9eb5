"""Command-line options that several ``slumplab`` commands share."""

from __future__ import annotations

from pathlib import Path

from slumplab.validation.cache import ENV_VAR as CACHE_ENV_VAR


def add_cache_options(p) -> None:
    """``--cache DIR`` and ``--no-cache`` (the solver run cache, see :func:`cache_dir`)."""
    p.add_argument("--cache", metavar="DIR",
                   help=f"run cache folder (default ${CACHE_ENV_VAR}, else the user's cache "
                        "folder, shared by every working folder)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")


def add_order_option(p, default: int, what: str) -> None:
    """``--order 1|2``: the spatial order of the runs (1: the paper's first-order Godunov
    scheme; 2: MUSCL with minmod slopes and Heun's method)."""
    p.add_argument("--order", type=int, choices=(1, 2), default=default,
                   help=f"spatial order of {what}: 1, the paper's first-order Godunov scheme, "
                        "or 2, MUSCL (minmod slopes, Heun's method), which converges the "
                        "deposit depth and its 1 mm edge on the grids the suite uses "
                        f"(default {default})")


def cache_dir(args) -> Path | None:
    """The run cache folder the options name: None with ``--no-cache``, else ``--cache``,
    else :func:`slumplab.validation.cache.default_cache_dir`."""
    if args.no_cache:
        return None
    if args.cache:
        return Path(args.cache)
    from slumplab.validation.cache import default_cache_dir
    return default_cache_dir()


__all__ = ["add_cache_options", "add_order_option", "cache_dir"]
