"""One JSON conversion (validation.jsonready) and one model-source digest (model.sources)."""

from __future__ import annotations

import json
import math

import numpy as np

from slumplab.model.sources import KERNELS_DIR, MODEL_DIR, source_digest
from slumplab.validation.jsonready import json_ready


def test_numpy_values_and_missing_numbers_become_standard_json():
    got = json_ready({1: np.float32("nan"), "a": (np.int64(3), np.bool_(True), np.arange(2.0)),
                      "b": math.inf, "c": -math.inf, "d": "x", "e": None, "f": 0.5})
    assert got == {"1": None, "a": [3, True, [0.0, 1.0]], "b": None, "c": None, "d": "x",
                   "e": None, "f": 0.5}
    assert type(got["a"][0]) is int and type(got["a"][1]) is bool
    json.dumps(got, allow_nan=False)   # would raise on a NaN or a numpy value left behind


def test_nested_arrays_with_nan_are_cleaned_too():
    assert json_ready([np.array([[1.0, np.nan]])]) == [[[1.0, None]]]


def test_source_digest_changes_with_a_file_name_or_its_bytes(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.py").write_text("y = 2\n")
    (tmp_path / "notes.txt").write_text("not a source")
    first = source_digest(tmp_path)
    (tmp_path / "notes.txt").write_text("edited")      # not a .py file: no change
    assert source_digest(tmp_path) == first
    (tmp_path / "sub" / "b.py").write_text("y = 3\n")
    second = source_digest(tmp_path)
    assert second != first
    (tmp_path / "sub" / "b.py").rename(tmp_path / "sub" / "c.py")
    assert source_digest(tmp_path) not in (first, second)


def test_the_model_digest_covers_the_kernels():
    assert KERNELS_DIR.parent == MODEL_DIR
    assert {p.name for p in KERNELS_DIR.glob("*.py")} >= {"stepper.py", "riemann.py"}
    assert source_digest(MODEL_DIR) != source_digest(KERNELS_DIR)
