"""numba's thread count goes through slumplab.model.threads: clamped, and restored."""

from __future__ import annotations

import numba
import pytest

from slumplab.model.threads import clamp_threads, numba_threads, set_numba_threads

LIMIT = numba.config.NUMBA_NUM_THREADS


def test_clamp_keeps_counts_numba_can_run():
    assert clamp_threads(0) == 1
    assert clamp_threads(-3) == 1
    assert clamp_threads(1) == 1
    assert clamp_threads(LIMIT) == LIMIT
    assert clamp_threads(LIMIT + 5) == LIMIT


def test_context_manager_sets_clamped_count_and_restores_it():
    before = numba.get_num_threads()
    with numba_threads(LIMIT + 100) as n:
        assert n == LIMIT == numba.get_num_threads()
        with numba_threads(1) as inner:
            assert inner == 1 == numba.get_num_threads()
        assert numba.get_num_threads() == LIMIT   # the inner block gave back the outer count
    assert numba.get_num_threads() == before


def test_count_is_restored_when_the_block_raises():
    before = numba.get_num_threads()
    with pytest.raises(RuntimeError, match="boom"):
        with numba_threads(1):
            raise RuntimeError("boom")
    assert numba.get_num_threads() == before


def test_none_leaves_the_count_alone():
    before = numba.get_num_threads()
    with numba_threads(None) as n:
        assert n == before == numba.get_num_threads()


def test_set_numba_threads_is_for_good():
    before = numba.get_num_threads()
    try:
        assert set_numba_threads(0) == 1
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(before)
