"""Test-wide settings: the run cache of ``slumplab validate`` goes to a temporary folder,
never to the user's cache folder, and its key to another one, never to the user's
configuration folder."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_run_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("SLUMPLAB_CACHE", str(tmp_path_factory.mktemp("run-cache")))
    mp.setenv("SLUMPLAB_CACHE_KEY", str(tmp_path_factory.mktemp("cache-key") / "cache-key"))
    yield
    mp.undo()
