"""How slumplab starts child processes: ``spawn``, on every platform.

A slumplab process runs numba's worker threads (and often a progress thread) by the time
it wants children.  ``fork`` copies only the thread that calls it, so a lock another
thread held at that moment stays locked in the child for good, and Python warns of it
since 3.12; ``spawn`` starts a fresh interpreter that imports what it needs, the same way
on Linux, macOS and Windows.  The policy is written down in docs/architecture.md ("Child
processes"); every process pool of the package takes its context from here or names
``"spawn"`` itself.
"""

from __future__ import annotations

import multiprocessing

#: The start method of every child process slumplab starts.
START_METHOD = "spawn"


def child_context():
    """The :mod:`multiprocessing` context of :data:`START_METHOD`, for a process pool's
    ``mp_context``."""
    return multiprocessing.get_context(START_METHOD)


__all__ = ["START_METHOD", "child_context"]
