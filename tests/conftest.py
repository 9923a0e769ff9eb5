"""Test-wide settings and shared fixtures.

The run cache of ``slumplab validate`` goes to a temporary folder, never to the user's cache
folder, and its key to another one, never to the user's configuration folder.  ``cache``
and ``twin_store`` are the run cache and the twin store that test modules share among
their own tests (module scope: one module's runs never reach another module's cache).
"""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(autouse=True, scope="session")
def _private_run_cache(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setenv("SLUMPLAB_CACHE", str(tmp_path_factory.mktemp("run-cache")))
    mp.setenv("SLUMPLAB_CACHE_KEY", str(tmp_path_factory.mktemp("cache-key") / "cache-key"))
    yield
    mp.undo()


@pytest.fixture(scope="module")
def cache(tmp_path_factory) -> Path:
    """An empty run-cache folder for one test module, shared by its tests."""
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def twin_store(tmp_path_factory, cache):
    """A function ``twin_store(*twins) -> Path`` that ingests twins into a fresh store.

    Each call writes the twins' folders under a new work folder, adds them with
    ``slumplab ingest`` (their model runs go through the module's ``cache``) and returns the
    store's folder.  A twin listed twice is ingested once.
    """
    from slumplab.twins import ingest_twin

    def make(*twins) -> Path:
        work = tmp_path_factory.mktemp("twin-store")
        store_dir = work / "store"
        for twin in {t.exp_id: t for t in twins}.values():
            ingest_twin(twin, work / "in", store_dir, cache)
        return store_dir

    return make
