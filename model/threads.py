"""numba's thread count, set in one place: clamped to what numba started with, restored after.

numba starts ``numba.config.NUMBA_NUM_THREADS`` worker threads when it first runs a
parallel kernel and never more; :func:`numba.set_num_threads` raises for a count above that
or below 1.  Callers ask for the count they want (a user's ``--threads``, or 1 where runs
go one at a time and a second thread would only compete for a shared core) and get the
nearest count numba can run.  The count is per calling thread, as numba keeps it.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import numba


def clamp_threads(n: int) -> int:
    """The thread count numba can run nearest to ``n``: within 1 and
    ``numba.config.NUMBA_NUM_THREADS`` [-]."""
    return max(1, min(int(n), int(numba.config.NUMBA_NUM_THREADS)))


def current_threads() -> int:
    """The numba thread count in force for the calling thread [-]."""
    return numba.get_num_threads()


def set_numba_threads(n: int) -> int:
    """Set numba's thread count to :func:`clamp_threads` of ``n`` for good; returns it.

    For scripts that choose the count once for the whole process; code that runs inside
    another caller uses :func:`numba_threads`, which restores the caller's count.
    """
    count = clamp_threads(n)
    numba.set_num_threads(count)
    return count


@contextmanager
def numba_threads(n: int | None) -> Iterator[int]:
    """Run the ``with`` block on :func:`clamp_threads` of ``n`` numba threads.

    Parameters
    ----------
    n : int or None
        Threads wanted [-]; None leaves the count as it is.

    Yields
    ------
    int
        The count in force inside the block [-].

    The count in force before the block is restored when it ends, however it ends.
    """
    previous = numba.get_num_threads()
    count = previous if n is None else set_numba_threads(n)
    try:
        yield count
    finally:
        numba.set_num_threads(previous)


__all__ = ["clamp_threads", "current_threads", "set_numba_threads", "numba_threads"]
