"""Files slumplab creates take the user's umask (a lab group can read a shared store),
never a private mode that the temporary-file functions would leave."""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from slumplab.labdata.safeio import umask_mode
from slumplab.reports.cli import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lab-minimal"

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")


@pytest.fixture
def umask():
    old = os.umask(0o022)

    def set_(mask):
        os.umask(mask)

    yield set_
    os.umask(old)


def _modes(root: Path, skip=(".lock",)) -> dict:
    out = {}
    for p in [root, *root.rglob("*")]:
        if p.name in skip:
            continue
        out[str(p.relative_to(root))] = stat.S_IMODE(p.stat().st_mode)
    return out


@pytest.mark.parametrize("mask, file_mode, dir_mode", [(0o022, 0o644, 0o755),
                                                       (0o077, 0o600, 0o700)])
def test_an_ingested_store_follows_the_umask(tmp_path, capsys, umask, mask, file_mode,
                                             dir_mode):
    umask(mask)
    assert umask_mode(0o666) == file_mode and umask_mode(0o777) == dir_mode
    src = tmp_path / "e"
    shutil.copytree(EXAMPLE, src)
    store = tmp_path / "store"
    assert main(["ingest", str(src), "--store", str(store)]) == 0
    modes = _modes(store / "experiments")
    assert any(k.endswith("perimeter.csv") for k in modes)
    for name, mode in modes.items():
        want = dir_mode if (store / "experiments" / name).is_dir() else file_mode
        assert mode == want, (name, oct(mode))


def test_simulate_output_follows_the_umask(tmp_path, capsys, umask):
    umask(0o022)
    out = tmp_path / "run"
    assert main(["simulate", "--slope", "10deg", "--dx", "20mm", "--nx", "100", "--ny", "60",
                 "--order", "1", "--out", str(out)]) == 0
    for name, mode in _modes(out).items():
        assert mode == (0o755 if (out / name).is_dir() else 0o644), (name, oct(mode))
