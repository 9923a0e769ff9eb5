"""Friction parameter sets saved in a user store (labdata.paramsets): no solver runs."""

from __future__ import annotations

import json

import pytest

from slumplab.labdata.paramsets import (SavedSetError, load_saved_set, save_set,
                                        saved_set_names)
from slumplab.labdata.store import open_store

COULOMB_ROW = {"set_id": "sand-coulomb", "friction_model": "coulomb", "delta": 29.25,
               "source": "test"}
MUI_ROW = {"set_id": "sand-mu_i", "friction_model": "mu_i", "delta_s": 24.5, "delta_2": 31.0,
           "i0": 0.3}


def files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_save_and_read_back(tmp_path):
    store = open_store(tmp_path / "store")
    res = save_set(store, "sand", [COULOMB_ROW, MUI_ROW], {"experiments": ["a"], "ci": [1.0, None]})
    assert res.created and res.history is None
    assert saved_set_names(store) == ["sand"]
    got = load_saved_set(store, "sand")
    assert list(got.frame["set_id"]) == ["sand-coulomb", "sand-mu_i"]
    assert got.frame["delta"].pint.m_as("degree")[0] == 29.25
    assert got.frame["delta_2"].pint.m_as("degree")[1] == 31.0
    assert got.provenance == {"experiments": ["a"], "ci": [1.0, None]}
    # the bundled Table II is not touched by a saved set
    assert "sand-coulomb" not in set(store.friction_sets()["set_id"])
    assert store.experiment_ids() == open_store(None).experiment_ids()


def test_force_replaces_and_keeps_the_old_version(tmp_path):
    store = open_store(tmp_path / "store")
    save_set(store, "sand", [COULOMB_ROW], {"v": 1})
    old = files(tmp_path / "store" / "friction_sets" / "sand")
    with pytest.raises(SavedSetError, match="already saved.*--force"):
        save_set(store, "sand", [MUI_ROW], {"v": 2})
    assert files(tmp_path / "store" / "friction_sets" / "sand") == old     # untouched
    res = save_set(store, "sand", [MUI_ROW], {"v": 2}, force=True)
    assert not res.created
    assert res.history.parent == tmp_path / "store" / ".history" / ".friction_sets" / "sand"
    assert files(res.history) == old                       # the old version, byte for byte
    new = load_saved_set(store, "sand")
    assert list(new.frame["friction_model"]) == ["mu_i"] and new.provenance == {"v": 2}
    assert "delta" not in new.frame.columns                # a new version, not a merge


@pytest.mark.parametrize("name, rows, words", [
    ("bad name", [COULOMB_ROW], "unsafe parameter set name"),
    ("NUL", [COULOMB_ROW], "reserved on Windows"),
    ("sand", [{**COULOMB_ROW, "friction_model": "viscous"}], "unknown friction model"),
])
def test_bad_input_writes_nothing(tmp_path, name, rows, words):
    store = open_store(tmp_path / "store")
    with pytest.raises(SavedSetError, match=words):
        save_set(store, name, rows, {})
    assert not (tmp_path / "store" / "friction_sets").exists()


def test_unknown_name_lists_the_saved_ones(tmp_path):
    store = open_store(tmp_path / "store")
    save_set(store, "sand", [COULOMB_ROW], {})
    with pytest.raises(SavedSetError, match=r"unknown friction parameter set 'gravel'.*sand"):
        load_saved_set(store, "gravel")
    with pytest.raises(SavedSetError, match="no user store"):
        save_set(open_store(None), "sand", [COULOMB_ROW], {})


def test_a_damaged_set_is_refused(tmp_path):
    store = open_store(tmp_path / "store")
    save_set(store, "sand", [COULOMB_ROW], {"v": 1})
    p = tmp_path / "store" / "friction_sets" / "sand" / "provenance.json"
    p.write_text(json.dumps({"v": 2}))
    with pytest.raises(SavedSetError, match="damaged"):
        load_saved_set(store, "sand")


# ------------------------------------------------ saved sets checked like tables on load
PROVENANCE = {
    "name": "sand", "experiments": ["maeno2013-d100-M0.5-th10"], "solver_version": "0",
    "resolution": {"name": "quick", "dx_m": 0.01}, "command": "slumplab calibrate",
    "laws": {"coulomb": {
        "set_id": "sand-coulomb", "parameters": {"delta": 29.25},
        "ci95": {"delta": [29.0, 29.5]}, "ci95_kind": {"delta": "profile"},
        "identifiable": {"delta": True}, "standard_error": {"delta": 0.1},
        "objective": {"chi2": 1.0, "n_residuals": 10, "reduced_chi2": 0.1}}}}


def _edit_table(old, new):
    def edit(folder):
        path = folder / "friction_sets.csv"
        text = path.read_text(encoding="utf-8")
        assert old in text
        path.write_text(text.replace(old, new, 1), encoding="utf-8")
    return edit


def _edit_provenance(change):
    def edit(folder):
        path = folder / "provenance.json"
        data = json.loads(path.read_text(encoding="utf-8"))
        path.write_text(change(data), encoding="utf-8")
    return edit


def _law(**changes):
    def change(data):
        data["laws"]["coulomb"].update(changes)
        return json.dumps(data)
    return change


def _duplicate_row(folder):
    path = folder / "friction_sets.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    path.write_text("\n".join(lines + [lines[-1]]) + "\n", encoding="utf-8")


#: (hand edit of a saved set, its manifest recomputed; fragment of the exit-2 message)
SAVED_SET_CASES = [
    (_edit_table("29.25", "-10"), "a friction angle must lie in (0, 90) degrees, got -10"),
    (_edit_table("29.25", "95"), "a friction angle must lie in (0, 90) degrees, got 95"),
    (_edit_table("29.25", ""), "missing value: a coulomb set needs delta"),
    (_duplicate_row, "duplicate set id 'sand-coulomb'"),
    (_edit_provenance(_law(parameters={"delta": "29.25"})),
     "laws.coulomb.parameters must be an object of finite numbers"),
    (_edit_provenance(_law(ci95={"delta": 3})), "laws.coulomb.ci95.delta must be a pair"),
    (_edit_provenance(_law(objective=[])), "laws.coulomb.objective must be an object"),
    (_edit_provenance(lambda d: json.dumps({**d, "experiments": "all"})),
     "experiments must be a list of strings"),
    (_edit_provenance(lambda d: '{"laws": ' + "[" * 5000 + "]" * 5000 + "}"),
     "nested more than 16 deep"),
    (_edit_provenance(lambda d: '{"laws": ' + "[" * 12 + "]" * 12 + "}"),
     "laws must be an object"),
    (_edit_provenance(_law(parameters={"delta": 41.05}, ci95={"delta": [41.0, 41.1]})),
     "sand-coulomb: delta = 41.05 in provenance.json but 29.25 in friction_sets.csv"),
]


@pytest.mark.parametrize("edit,fragment", SAVED_SET_CASES,
                         ids=[c[1][:40] for c in SAVED_SET_CASES])
def test_a_hand_edited_saved_set_is_refused_on_load_with_exit_2(edit, fragment, tmp_path,
                                                                monkeypatch, capsys):
    from slumplab.labdata.storefiles import write_manifest
    from slumplab.reports.cli import main
    from slumplab.validation import harness

    def _ran(*_a, **_k):
        raise AssertionError("validate ran")

    store = open_store(tmp_path / "store")
    save_set(store, "sand", [COULOMB_ROW], PROVENANCE)
    assert load_saved_set(store, "sand").provenance == PROVENANCE     # valid as saved
    folder = tmp_path / "store" / "friction_sets" / "sand"
    edit(folder)
    write_manifest(folder)                 # the manifest recomputed: it cannot tell
    monkeypatch.setattr(harness, "run_harness", _ran)
    code = main(["validate", "--store", str(tmp_path / "store"), "--params", "sand",
                 "--quiet", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert fragment in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_a_name_that_differs_only_by_case_is_refused(tmp_path, capsys):
    from slumplab.reports.cli import main

    store = open_store(tmp_path / "store")
    save_set(store, "fs1", [COULOMB_ROW], {})
    for name, force in (("FS1", False), ("Fs1", True)):
        with pytest.raises(SavedSetError, match="'fs1' is already saved .* differs from it "
                                                "only by case"):
            save_set(store, name, [COULOMB_ROW], {}, force=force)
    code = main(["calibrate", "--store", str(tmp_path / "store"), "--experiments", "x",
                 "--save", "FS1", "--quiet"])
    assert code == 2 and "differs from it only by case" in capsys.readouterr().err
    assert saved_set_names(store) == ["fs1"]


def test_a_saved_set_that_cannot_stop_the_mass_is_named_in_a_warning(tmp_path):
    from slumplab.model.arrest import NoArrestWarning
    from slumplab.validation.cases import build_cases, param_sets_of, parse_resolution

    store = open_store(tmp_path / "store")
    save_set(store, "slippery", [{**COULOMB_ROW, "delta": 5.0}], {})
    params = param_sets_of(load_saved_set(store, "slippery"))
    with pytest.warns(NoArrestWarning, match="maeno2013-d100-M0.5-th10 with sand-coulomb"):
        build_cases(store, parse_resolution("quick"), experiments=["maeno2013-d100-M0.5-th10"],
                    params=params)
