"""``slumplab simulate``: the summary, the paper defaults it reports and ``deposit.nc``."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from slumplab._version import __version__, software_versions
from slumplab.reports.cli import main
from slumplab.reports.outdir import MARKER

xr = pytest.importorskip("xarray")

#: a coarse grid on the paper's plane (2 m x 1.2 m in 20 mm cells), so that runs are cheap
GRID = ["--dx", "20mm", "--nx", "100", "--ny", "60"]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "out"
    code = main(["simulate", *GRID, "--out", str(out), "--json"])
    return code, out


def test_simulate_writes_a_netcdf_with_units_on_every_variable(written):
    code, out = written
    assert code == 0
    # the two files and the marker that lets a later run replace the folder
    assert sorted(p.name for p in out.iterdir()) == sorted(["deposit.nc", "deposit.png",
                                                            MARKER])
    with xr.open_dataset(out / "deposit.nc") as ds:
        for name in ds.variables:
            assert ds[name].attrs.get("units"), name
            assert ds[name].attrs.get("long_name"), name
        assert ds["h"].dims == ("y", "x") and ds.sizes == {"x": 100, "y": 60}   # CF order
        assert ds["h"].attrs["units"] == "m" and ds["hu"].attrs["units"] == "m2 s-1"
        scene = json.loads(ds.attrs["scene"])
        summary = json.loads(ds.attrs["summary"])
        assert ds.attrs["solver_version"]
        # the version of slumplab and of the packages the numbers depend on, as results.json
        assert ds.attrs["slumplab_version"] == __version__
        assert json.loads(ds.attrs["versions"]) == software_versions()
        assert json.loads(ds.attrs["versions"])["slumplab"] == __version__
        # x and y are cell centres from the release axis (0.5 m from the top, centred across)
        np.testing.assert_allclose(ds["x"].values, (np.arange(100) + 0.5) * 0.02 - 0.5)
        np.testing.assert_allclose(ds["y"].values, (np.arange(60) + 0.5) * 0.02 - 0.6)
        volume = float(ds["h"].sum()) * 0.02**2
    assert scene["dx"] == 0.02 and scene["nx"] == 100
    assert summary["status"] == ds.attrs["status"] == "arrested"
    # the paper's 0.5 kg at 1.4 g/cm^3 is 3.57e-4 m^3; the run conserves it
    assert volume == pytest.approx(0.5 / 1400.0, rel=1e-9)


def test_the_netcdf_holds_the_same_fields_as_the_solver(written):
    from slumplab.model import Coulomb, paper_scene, simulate

    _, out = written
    with xr.open_dataset(out / "deposit.nc") as ds:
        h, hu = ds["h"].values, ds["hu"].values
        h0 = json.loads(ds.attrs["scene"])["releases"][0]["height"]
    # the column height the command derived from 0.5 kg (checked above through the volume)
    res = simulate(paper_scene(h0, math.radians(10), Coulomb(math.radians(30)), dx=0.02,
                               nx=100, ny=60))
    np.testing.assert_array_equal(h, res.h.T)     # stored (y, x), the solver holds (x, y)
    np.testing.assert_array_equal(hu, res.hu.T)


def test_json_summary_reports_the_paper_defaults_it_used(capsys):
    code = main(["simulate", *GRID, "--mass", "0.5kg", "--r0", "5cm", "--json"])
    assert code == 0
    s = json.loads(capsys.readouterr().out)
    used = s["defaults_used"]
    assert "r0" not in used and "mass" not in used
    assert used["bulk_density"] == "1.4 g/cm^3" and used["grain"] == "100 um"
    assert used["delta"] == "30 deg" and "delta_s" not in used
    assert s["x_d_m"] > 0 and s["h_inf_m"] > 0


def test_text_summary_lists_the_defaults(capsys):
    code = main(["simulate", *GRID, "--h0", "4cm"])
    out = capsys.readouterr().out
    assert code == 0
    line = next(l for l in out.splitlines() if l.startswith("paper defaults"))
    assert "r0 5 cm" in line and "bulk_density" not in line  # h0 given: no density used


def test_hancock_stepping_runs_at_order_2_and_is_refused_at_order_1(capsys, tmp_path):
    assert main(["simulate", *GRID, "--order", "2", "--stepping", "hancock", "--json"]) == 0
    hancock = json.loads(capsys.readouterr().out)
    assert main(["simulate", *GRID, "--order", "2", "--json"]) == 0
    heun = json.loads(capsys.readouterr().out)
    assert hancock["status"] == heun["status"] == "arrested"
    assert hancock["x_d_m"] != heun["x_d_m"]  # another scheme, not the default run again
    assert hancock["x_d_m"] == pytest.approx(heun["x_d_m"], rel=0.1)
    assert main(["simulate", *GRID, "--stepping", "hancock"]) == 2
    assert "--stepping hancock is a second-order scheme: it needs --order 2" in (
        capsys.readouterr().err)
    toml = tmp_path / "scene.toml"
    toml.write_text('order = 2\nstepping = "hancock"\ndx = "20mm"\nnx = 100\nny = 60\n')
    assert main(["simulate", str(toml), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["x_d_m"] == hancock["x_d_m"]
    toml.write_text('stepping = "rk4"\n')
    assert main(["simulate", str(toml)]) == 2
    assert "stepping must be one of heun, hancock" in capsys.readouterr().err
