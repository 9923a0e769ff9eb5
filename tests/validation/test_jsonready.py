"""One JSON conversion (validation.jsonready) and one model-source digest (model.sources)."""

from __future__ import annotations

import json
import math

import numpy as np

from slumplab.model.sources import KERNELS_DIR, MODEL_DIR, source_digest
from slumplab.validation.jsonready import json_chunks, json_ready, json_text


def test_numpy_values_and_missing_numbers_become_standard_json():
    got = json_ready({1: np.float32("nan"), "a": (np.int64(3), np.bool_(True), np.arange(2.0)),
                      "b": math.inf, "c": -math.inf, "d": "x", "e": None, "f": 0.5})
    assert got == {"1": None, "a": [3, True, [0.0, 1.0]], "b": None, "c": None, "d": "x",
                   "e": None, "f": 0.5}
    assert type(got["a"][0]) is int and type(got["a"][1]) is bool
    json.dumps(got, allow_nan=False)   # would raise on a NaN or a numpy value left behind


def test_nested_arrays_with_nan_are_cleaned_too():
    assert json_ready([np.array([[1.0, np.nan]])]) == [[[1.0, None]]]


#: A result with nesting of every kind, numpy values, missing numbers and a residual table.
RESULT = {
    "law": "coulomb", 3: (np.int64(1), 2.5), "empty": {}, "none": [], "arr": np.arange(3.0),
    "nested": [[1, [2, {"k": np.float32(0.5)}]], {"x": [math.nan]}],
    "rows": [{"experiment": "e-1", "quantity": "front", "index": 0, "model": 0.25,
              "measured": 0.0, "sigma": 1e-3, "residual": 250.0, "fitted": True},
             {"experiment": 'a "quoted" }, { name', "quantity": "x_d", "index": np.int64(0),
              "model": math.nan, "measured": np.float64(0.1), "sigma": 1e-3,
              "residual": math.inf, "fitted": np.bool_(False)}],
    "mixed": [{"a": 1}, {"b": [1, 2]}],
}


def test_json_text_reads_back_as_json_ready():
    text = json_text(RESULT)
    assert json.loads(text) == json_ready(RESULT)
    assert "".join(json_chunks(RESULT)) == text
    assert "NaN" not in text and "Infinity" not in text


def test_json_text_indents_as_json_dumps_but_writes_a_record_a_line():
    plain = {k: v for k, v in RESULT.items() if k != "rows"}
    plain["mixed"] = [{"a": 1}, {"b": [1, 2]}]            # not all flat: indented
    assert json_text(plain) == json.dumps(json_ready(plain), indent=1)
    lines = json_text({"rows": RESULT["rows"]}).split("\n")
    assert lines[0] == "{" and lines[1] == ' "rows": [' and lines[-2:] == [" ]", "}"]
    assert [json.loads(ln.strip().rstrip(",")) for ln in lines[2:-2]] == \
        json_ready(RESULT["rows"])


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
