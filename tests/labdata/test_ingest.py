"""Ingestion: validate everything first, report every problem, write atomically or not at all.

All experiments here are synthetic fixtures generated in temporary folders.
"""

import os
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from slumplab.labdata import txn
from slumplab.labdata.ingest import IngestError, ingest
from slumplab.labdata.store import MANIFEST, PRESENT, open_store, verify_manifest
from slumplab.labdata.tables import magnitudes

from .conftest import FRONT, PERIMETER, PROFILE, RELEASE, make_experiment, snapshot


def rejected(src, root, **kw):
    """Ingest must fail and leave the store byte-for-byte unchanged; return the problems."""
    before = snapshot(root)
    with pytest.raises(IngestError) as exc:
        ingest(src, root, **kw)
    assert snapshot(root) == before
    return exc.value.problems


# --------------------------------------------------------------------------- success paths

def test_new_experiment_is_stored_with_raw_files_and_checksums(tmp_path, store_with_one):
    root = store_with_one
    exp = root / "experiments" / "synthetic-001"
    names = sorted(p.relative_to(exp).as_posix() for p in exp.rglob("*") if p.is_file())
    assert {"release.csv", "perimeter.csv", "profile.csv", "front.csv", "ingest.toml",
            MANIFEST} <= set(names)
    raw = [n for n in names if n.startswith("raw/")]
    assert sorted(n.split("/")[-1] for n in raw) == ["experiment.toml", "front.csv",
                                                     "perimeter.csv", "profile.csv"]
    # raw copies are byte-identical to the inputs
    src = tmp_path / "in" / "exp1"
    for n in raw:
        assert (exp / n).read_bytes() == (src / n.split("/")[-1]).read_bytes()
    assert verify_manifest(exp) == []
    log = tomllib.loads((exp / "ingest.toml").read_text())
    assert log["ingest"][0]["release"] is True
    assert {r["file"] for r in log["ingest"][0]["raw"]} == set(raw)

    store = open_store(root)
    e = store.experiments()
    assert len(e) == 41
    row = e.loc["synthetic-001"]
    assert row["origin"] == "user" and row["perimeter"] == row["profile"] == row["front"] == PRESENT
    m = store.measurements("synthetic-001")
    assert set(m) == {"perimeter", "profile", "front"}
    assert magnitudes(m["profile"]["depth"], "mm").tolist() == [1, 30, 12, 8]
    rel = store.release("synthetic-001")
    assert rel.h0 is None and rel.h0_source == "mass_volume"
    assert rel.mass.m_as("kg") == 0.5


def test_env_var_names_the_default_store(store_with_one, monkeypatch):
    monkeypatch.setenv("SLUMPLAB_STORE", str(store_with_one))
    assert "synthetic-001" in open_store().experiments().index
    monkeypatch.delenv("SLUMPLAB_STORE")
    assert "synthetic-001" not in open_store().experiments().index


def test_open_polygon_is_closed(tmp_path):
    src = make_experiment(tmp_path / "e", tables={"perimeter": ("p.csv", "x,y\ncm,cm\n0,0\n4,0\n4,3\n0,3\n")})
    r = ingest(src, tmp_path / "store")
    assert r.notes and "closed" in r.notes[0]
    x = magnitudes(open_store(tmp_path / "store").measurements("synthetic-001")["perimeter"]["x"])
    assert x.tolist() == [0, 4, 4, 0, 0]


def test_measured_h0_and_its_warning(tmp_path):
    rel = dict(RELEASE, h0='4.0 cm', h0_source="measured")
    root = tmp_path / "store"
    ingest(make_experiment(tmp_path / "e", release=rel, tables={}), root)
    store = open_store(root)
    assert store.h0("synthetic-001").m_as("cm") == 4.0
    w = [w for w in store.check() if w.experiment_id == "synthetic-001"]
    assert len(w) == 1 and w[0].reference == 0.8 and w[0].value == pytest.approx(0.90946, abs=1e-5)


def test_digitizer_export_with_options_and_with_sidecar(tmp_path, store_with_one):
    root = store_with_one
    f = tmp_path / "Default Dataset.csv"   # WebPlotDigitizer's default export name
    f.write_text("0.0,5.0\n0.1,6.2\n0.25,9.75\n")
    r = ingest(f, root, kind="front", experiment="maeno2013-d100-M0.5-th15",
               x_unit="s", y_unit="cm")
    assert r.tables == ("front",) and not r.release
    store = open_store(root)
    assert store.experiments().loc["maeno2013-d100-M0.5-th15", "front"] == PRESENT
    assert store.origin("maeno2013-d100-M0.5-th15") == "bundled:maeno2013"
    front = store.measurements("maeno2013-d100-M0.5-th15")["front"]
    assert magnitudes(front["front_position"], "m").tolist() == pytest.approx([0.05, 0.062, 0.0975])
    raw = list((root / "experiments" / "maeno2013-d100-M0.5-th15" / "raw").rglob("*.csv"))
    assert [p.name for p in raw] == ["Default_Dataset.csv"]

    g = tmp_path / "centre_profile.csv"
    g.write_text("x,y\n-5,1.0\n0,30\n8,12\n")   # a header line of titles, then x, depth
    (tmp_path / "centre_profile.toml").write_text(
        'experiment = "synthetic-001"\nkind = "profile"\nx_unit = "cm"\ny_unit = "mm"\n'
        'columns = ["x", "depth"]\nfixed = { y = "0 cm" }\nsource = "synthetic"\n')
    r = ingest(g, root, force=True)
    assert r.tables == ("profile",) and r.history is not None
    prof = open_store(root).measurements("synthetic-001")["profile"]
    assert magnitudes(prof["y"]).tolist() == [0, 0, 0]
    assert magnitudes(prof["depth"], "mm").tolist() == [1, 30, 12]


def test_force_keeps_the_previous_version(tmp_path, store_with_one):
    root = store_with_one
    exp = root / "experiments" / "synthetic-001"
    old = snapshot(exp)
    src = make_experiment(tmp_path / "v2", release=dict(RELEASE, mass="0.75 kg"),
                          tables={"front": ("front.csv", FRONT.replace("14", "15"))})
    problems = rejected(src, root)                        # without force: refused
    assert any("duplicate experiment id" in p.message for p in problems)
    assert any("already has a front table" in p.message for p in problems)
    r = ingest(src, root, force=True)
    assert r.history is not None and r.history.parent == root / ".history" / "synthetic-001"
    assert snapshot(r.history) == old                      # the old version, byte for byte
    store = open_store(root)
    assert store.release("synthetic-001").mass.m_as("kg") == 0.75
    assert magnitudes(store.measurements("synthetic-001")["front"]["front_position"])[-1] == 15
    assert set(store.measurements("synthetic-001")) == {"perimeter", "profile", "front"}
    assert verify_manifest(exp) == []
    log = tomllib.loads((exp / "ingest.toml").read_text())
    assert [e["force"] for e in log["ingest"]] == [False, True]
    # a second force keeps both previous versions
    r2 = ingest(src, root, force=True)
    assert len(list((root / ".history" / "synthetic-001").iterdir())) == 2 and r2.history != r.history


def test_checksum_detects_tampering(store_with_one):
    f = store_with_one / "experiments" / "synthetic-001" / "front.csv"
    f.write_text(f.read_text().replace("14", "41"))
    w = [w for w in open_store(store_with_one).check() if w.quantity == "sha256"]
    assert len(w) == 1 and "front.csv" in w[0].message


# --------------------------------------------------------------------------- rejections

def test_all_problems_in_all_files_are_reported_at_once(tmp_path, store_with_one):
    rel = dict(RELEASE, r0="5 kg", slope="95 deg", mass="-1 kg")
    del rel["bulk_density"]
    src = make_experiment(tmp_path / "bad", "synthetic-002", release=rel, tables={
        "perimeter": ("perimeter.csv", "x,y\ncm,cm\n0,0\n4,3\n4,0\n0,3\n0,0\n"),   # bow tie
        "profile": ("profile.csv", "x,y,depth\ncm,cm,mm\n0,0,-1\n1,0,nan\n"),
        "front": ("front.csv", "t,front_position\ns,cm\n0,1\n0,2\n"),
    }, extra_toml='colour = "blue"')
    problems = rejected(src, store_with_one)
    got = {(p.file, p.row, p.column) for p in problems}
    toml = "bad/experiment.toml"
    assert (toml, None, "release.r0") in got            # a length in kg
    assert (toml, None, "release.bulk_density") in got  # missing key
    assert (toml, None, "tables.colour") in got or (toml, None, "colour") in got  # unknown key
    assert ("bad/profile.csv", 3, "depth") in got       # negative depth
    assert ("bad/profile.csv", 4, "depth") in got       # NaN
    assert ("bad/front.csv", 4, "t") in got             # times not increasing
    assert any(p.file == "bad/perimeter.csv" and "self-intersecting" in p.message for p in problems)
    text = str(IngestError(problems))
    assert "nothing was written" in text and text.count("\n") == len(problems)
    assert "bad/profile.csv, row 3, column 'depth'" in text


def test_release_values_are_checked(tmp_path):
    rel = dict(RELEASE, mass="0 kg", slope="90 deg", h0_source="measured")
    problems = rejected(make_experiment(tmp_path / "e", release=rel, tables={}), tmp_path / "s")
    cols = {p.column for p in problems}
    assert {"release.mass", "release.slope", "release.h0_source"} <= cols
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("field,value,needle", [
    ("r0", "5 kg", "expected [length]"),
    ("mass", "0.5", "no unit"),
    ("slope", "5 percent", "angle unit"),
    ("bulk_density", "1.4 g", "expected [mass] / [length] ** 3"),
    ("grain_diameter", "100 furlongz", "not a unit"),
    ("mass", "nan kg", "not '<number> <unit>'"),
])
def test_wrong_or_missing_units_in_metadata(tmp_path, field, value, needle):
    problems = rejected(make_experiment(tmp_path / "e", release=dict(RELEASE, **{field: value}),
                                        tables={}), tmp_path / "s")
    assert [p.column for p in problems] == [f"release.{field}"]
    assert needle in problems[0].message


def test_bare_number_in_metadata_is_an_error(tmp_path):
    src = make_experiment(tmp_path / "e", tables={})
    toml = (src / "experiment.toml").read_text().replace('mass = "0.5 kg"', "mass = 0.5")
    (src / "experiment.toml").write_text(toml)
    problems = rejected(src, tmp_path / "s")
    assert problems[0].column == "release.mass" and "with its unit" in problems[0].message


@pytest.mark.parametrize("text,row,column,needle", [
    ("x,y\ncm,kg\n0,0\n1,0\n1,1\n", 2, "y", "expected [length]"),
    ("x,y\ncm,\n0,0\n1,0\n1,1\n", 2, "y", "missing unit"),
    ("x\ncm\n0\n", 1, "y", "missing required column"),
    ("x,y\ncm,cm\n0,0\n1,NaN\n1,1\n", 4, "y", "NaN"),
    ("x,y\ncm,cm\n0,0\n1,0\n1,", 5, "y", "missing value"),
    ("x,y\ncm,cm\n0,0\n1,0\n1,2.5e", 5, "y", "not a number"),
])
def test_bad_tables(tmp_path, store_with_one, text, row, column, needle):
    src = make_experiment(tmp_path / "e", "synthetic-009", tables={"perimeter": ("p.csv", text)})
    problems = rejected(src, store_with_one)
    hit = [p for p in problems if (p.file, p.row, p.column) == ("e/p.csv", row, column)]
    assert hit and needle in hit[0].message, problems


def test_binary_junk_and_huge_files(tmp_path, store_with_one):
    junk = bytes(range(256)) * 4
    src = make_experiment(tmp_path / "e", "synthetic-010", tables={"perimeter": ("p.csv", junk)})
    problems = rejected(src, store_with_one)
    assert problems[0].file == "e/p.csv" and "binary" in problems[0].message
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:       # a sparse file just over the default 20 MiB limit
        fh.truncate(20 * 1024 * 1024 + 1)
    problems = rejected(big, store_with_one, kind="front", experiment="synthetic-001",
                        x_unit="s", y_unit="cm")
    assert "over the limit" in problems[0].message
    ok = make_experiment(tmp_path / "e2", "synthetic-011")
    problems = rejected(ok, store_with_one, max_bytes=64)   # configurable limit
    assert all("over the limit of 64 bytes" in p.message for p in problems)


def test_duplicate_ids(tmp_path, store_with_one):
    problems = rejected(make_experiment(tmp_path / "a", "SYNTHETIC-001"), store_with_one)
    assert any("letter case" in p.message for p in problems)
    problems = rejected(make_experiment(tmp_path / "b", "maeno2013-d100-M0.5-th00"),
                        store_with_one, force=True)
    assert any("bundled experiment" in p.message for p in problems)
    problems = rejected(make_experiment(tmp_path / "c", "synthetic-404", release=None),
                        store_with_one)
    assert any("unknown experiment" in p.message for p in problems)


@pytest.mark.parametrize("bad_id", ["../evil", "a/b", ".hidden", "x" * 65, "", "a b", "..", "é"])
def test_unsafe_ids_are_refused(tmp_path, bad_id):
    problems = rejected(make_experiment(tmp_path / "e", bad_id.replace('"', ""), tables={}),
                        tmp_path / "s")
    assert any(p.column == "experiment.id" for p in problems)


def test_paths_cannot_escape(tmp_path, store_with_one):
    (tmp_path / "outside.csv").write_text(PERIMETER)
    src = make_experiment(tmp_path / "e", "synthetic-012", tables={})
    with open(src / "experiment.toml", "a") as fh:
        fh.write('[tables]\nperimeter = "../outside.csv"\n')
    problems = rejected(src, store_with_one)
    assert any(p.column == "tables.perimeter.file" and "unsafe file name" in p.message
               for p in problems)
    src2 = make_experiment(tmp_path / "e2", "synthetic-013", tables={})
    os.symlink(tmp_path / "outside.csv", src2 / "perimeter.csv")
    with open(src2 / "experiment.toml", "a") as fh:
        fh.write('[tables]\nperimeter = "perimeter.csv"\n')
    problems = rejected(src2, store_with_one)
    assert any("symbolic link" in p.message for p in problems)


def test_truncated_or_invalid_toml(tmp_path, store_with_one):
    src = make_experiment(tmp_path / "e", "synthetic-014")
    text = (src / "experiment.toml").read_text()
    (src / "experiment.toml").write_text(text[: len(text) // 3] + '\nmass = "0.5')
    problems = rejected(src, store_with_one)
    assert problems[0].file == "e/experiment.toml" and "invalid TOML" in problems[0].message
    assert problems[0].row is not None


def test_digitizer_needs_units_of_the_right_dimension(tmp_path, store_with_one):
    f = tmp_path / "wpd.csv"
    f.write_text("1,2\n3,4\n5,1\n")
    problems = rejected(f, store_with_one, kind="perimeter", experiment="synthetic-001",
                        x_unit="cm", force=True)
    assert [p.column for p in problems] == ["y"] and "no unit" in problems[0].message
    problems = rejected(f, store_with_one, kind="perimeter", experiment="synthetic-001",
                        x_unit="cm", y_unit="s", force=True)
    assert problems[0].column == "y" and "expected [length]" in problems[0].message
    problems = rejected(f, store_with_one, kind="profile", experiment="synthetic-001",
                        x_unit="cm", y_unit="mm", force=True)
    assert any(p.column == "y" and "fixed" in p.message for p in problems)
    (tmp_path / "wpd.toml").write_text('kind = "front"\n')
    problems = rejected(f, store_with_one, kind="perimeter", experiment="synthetic-001",
                        x_unit="cm", y_unit="cm", force=True)
    assert any("sidecar says" in p.message for p in problems)


bad_cells = st.sampled_from(["", "nan", "NaN", "abc", "1e", "inf", "--1", "0x10", "1,5"])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(row=st.integers(0, 3), col=st.integers(0, 2), cell=bad_cells)
def test_any_bad_cell_is_pinpointed_and_nothing_is_written(row, col, cell):
    lines = PROFILE.strip().split("\n")
    fields = lines[2 + row].split(",")
    fields[col] = f'"{cell}"' if "," in cell else cell
    lines[2 + row] = ",".join(fields)
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        root = d / "store"
        ingest(make_experiment(d / "first", "synthetic-100"), root)
        src = make_experiment(d / "e", "synthetic-101",
                              tables={"profile": ("profile.csv", "\n".join(lines) + "\n")})
        before = snapshot(root)
        with pytest.raises(IngestError) as exc:
            ingest(src, root)
        assert snapshot(root) == before
        name = ["x", "y", "depth"][col]
        assert any((p.file, p.row, p.column) == ("e/profile.csv", 3 + row, name)
                   for p in exc.value.problems), exc.value.problems


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(unit=st.sampled_from(["kg", "s", "degree", "dimensionless", "g/cm^3", "kg*", "1/m", "K"]),
       which=st.sampled_from(["x", "y", "depth"]))
def test_any_wrong_unit_is_rejected(unit, which):
    header = {"x": "cm", "y": "cm", "depth": "mm"}
    header[which] = unit
    text = "x,y,depth\n" + ",".join(header.values()) + "\n0,0,1\n1,0,2\n"
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        src = make_experiment(d / "e", tables={"profile": ("profile.csv", text)})
        with pytest.raises(IngestError) as exc:
            ingest(src, d / "store")
        assert not (d / "store").exists()
        assert [(p.row, p.column) for p in exc.value.problems] == [(2, which)]


# --------------------------------------------------------------------------- interruption

def test_interrupted_commit_is_read_as_the_old_version_and_rolled_back_by_the_next_ingest(
        tmp_path, store_with_one, monkeypatch):
    root = store_with_one
    before = snapshot(root)
    src = make_experiment(tmp_path / "v2", release=dict(RELEASE, mass="0.6 kg"))
    real_rename = os.rename
    calls = []

    def crashing_rename(a, b):
        calls.append((a, b))
        if len(calls) == 2:   # old version moved to .history; new not yet in place
            raise KeyboardInterrupt("power cut")
        return real_rename(a, b)

    monkeypatch.setattr(txn.os, "rename", crashing_rename)
    monkeypatch.setattr(txn, "rollback", lambda *a, **k: None)   # a crash runs no clean-up
    with pytest.raises(KeyboardInterrupt):
        ingest(src, root, force=True)
    assert not (root / "experiments" / "synthetic-001").exists()   # the half-done state
    monkeypatch.undo()
    half = snapshot(root)
    store = open_store(root)                      # opening and reading write nothing ...
    assert store.release("synthetic-001").mass.m_as("kg") == 0.5    # ... and see the old version
    assert set(store.measurements("synthetic-001")) == {"perimeter", "profile", "front"}
    assert store.experiments().loc["synthetic-001", "perimeter"] == PRESENT
    assert snapshot(root) == half
    other = make_experiment(tmp_path / "other", "synthetic-777")
    ingest(other, root)                           # the next ingest recovers, under the lock
    after = snapshot(root)
    assert {k: v for k, v in after.items() if "synthetic-777" not in k} == before
    assert open_store(root).release("synthetic-001").mass.m_as("kg") == 0.5


def test_exception_during_commit_rolls_back_at_once(tmp_path, store_with_one, monkeypatch):
    root = store_with_one
    before = snapshot(root)
    real_rename = os.rename
    calls = []

    def failing_rename(a, b):
        calls.append(1)
        if len(calls) == 2:
            raise OSError("disk full")
        return real_rename(a, b)

    monkeypatch.setattr(txn.os, "rename", failing_rename)
    with pytest.raises(OSError):
        ingest(make_experiment(tmp_path / "v2"), root, force=True)
    monkeypatch.undo()
    assert snapshot(root) == before


def test_failure_while_staging_leaves_store_unchanged(tmp_path, store_with_one, monkeypatch):
    import slumplab.labdata.ingest as ing
    root = store_with_one
    before = snapshot(root)
    real = ing.atomic_write_bytes
    n = []

    def flaky(path, data):
        n.append(1)
        if len(n) == 3:
            raise OSError("I/O error")
        return real(path, data)

    monkeypatch.setattr(ing, "atomic_write_bytes", flaky)
    with pytest.raises(OSError):
        ingest(make_experiment(tmp_path / "v2"), root, force=True)
    assert snapshot(root) == before


