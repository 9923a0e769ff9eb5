"""The bounded TOML reader: refuses before parsing what would be expensive; used everywhere."""

from __future__ import annotations

import re
import time
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from slumplab.labdata.safetoml import TOMLError, _strip, load_toml

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("text", [
    'a = 1\n[t]\nb.c = "x.y.z" # c.d\ns = """a""""\nl = \'\'\'q\'\'\'\'\n',
    '[[arr.b]]\nx = [[1.5, 2.5], [3]]\ny = { p.q = 1, r = [1, {s = 2}] }\n',
    'd = 1979-05-27T07:32:00.999Z\nm = """\nline [ { . \\""" \n"""\n',
    '"quoted.key" = "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["\n',
])
def test_valid_toml_reads_as_tomllib_reads_it(text):
    assert load_toml(text) == tomllib.loads(text)


@pytest.mark.parametrize("text, fragment", [
    (".".join(["a"] * 100_000) + " = 1", "more than 32 dotted parts"),
    (".".join(['"a"'] * 40) + " = 1", "more than 32 dotted parts"),
    ("[" + ".".join(["t"] * 40) + "]\n", "more than 32 dotted parts"),
    ("x = " + "[" * 1000 + "]" * 1000, "nested more than 32 deep"),
    ("x = " + "{a = " * 50_000 + "1" + "}" * 50_000, "more than 10000"),
    ("x = " + "{a = " * 40 + "1" + "}" * 40, "nested more than 32 deep"),
    ("".join(f"k{i} = 1\n" for i in range(10_001)), "10001 keys, more than 10000"),
])
def test_hostile_toml_refused_fast(text, fragment):
    t0 = time.perf_counter()
    with pytest.raises(TOMLError) as exc:
        load_toml(text, source="x.toml")
    assert fragment in str(exc.value) and str(exc.value).startswith("x.toml")
    # printed, not asserted (speed is never asserted): the refusal happens before parsing
    print(f"refused in {time.perf_counter() - t0:.3f} s: {exc.value.reason}")


def test_dots_in_strings_comments_and_values_are_not_key_parts():
    text = ('a = "' + "." * 100 + '"\n# ' + "." * 100 + "\nb = [" + ", ".join(["1.5"] * 100)
            + "]\n")
    assert load_toml(text)["b"] == [1.5] * 100


def test_size_limit_and_encoding(tmp_path):
    with pytest.raises(TOMLError, match="over the limit of 10 bytes"):
        load_toml("a = 12345678901", max_bytes=10)
    p = tmp_path / "f.toml"
    p.write_bytes(b"a = '\xff'")
    with pytest.raises(TOMLError, match="not UTF-8"):
        load_toml(p)
    p.write_text("a = [1,\n")
    with pytest.raises(TOMLError, match=r"f\.toml.*invalid TOML"):
        load_toml(p)
    assert isinstance(TOMLError("s", 1, "r"), tomllib.TOMLDecodeError)


def test_every_toml_read_in_the_repository_goes_through_the_bounded_reader():
    uses = []
    for f in REPO.glob("*/**/*.py"):
        if ".venv" in f.parts or f.parts[len(REPO.parts)] == "tests" or f.name == "safetoml.py":
            continue
        text = f.read_text(encoding="utf-8")
        uses += [f"{f.relative_to(REPO)}: {m.group()}"
                 for m in re.finditer(r"tomllib\.loads?\(|(?<![\w.])toml\.load", text)]
    assert uses == []


def test_scene_and_tolerance_files_are_bounded(tmp_path):
    from slumplab.validation import scenes, tolerances

    bad = tmp_path / "scene.toml"
    bad.write_text(".".join(["a"] * 40_000) + " = 1\n")
    with pytest.raises(scenes.SceneInputError, match="dotted parts"):
        scenes.read_scene_toml(bad)
    bad.write_text("x = " + "[" * 1000 + "]" * 1000 + "\n")
    with pytest.raises(tolerances.ToleranceError, match="nested more than"):
        tolerances.load(bad)


#: A triple quote whose string never closes (its would-be closers are escaped), then a short
#: string and a backslash, so that a scan reading the opener as an empty string and a quote
#: meets the next triple quote in code again.
UNCLOSED = '"""x"\\'


@pytest.mark.parametrize("prefix", ["", "a = "])
def test_unclosed_triple_quotes_are_refused_in_one_pass(prefix):
    work = {}
    for kb in (24, 96):
        text = prefix + UNCLOSED * (kb * 1024 // len(UNCLOSED))
        with pytest.raises(TOMLError, match=r"^x\.toml.*invalid TOML"):
            load_toml(text, source="x.toml")
        work[kb] = _strip(text).visited
        assert work[kb] <= 2 * len(text)       # every character visited at most twice
    assert work[96] <= 4.2 * work[24]          # four times the text, four times the work


def _reference_strip(text: str) -> str:
    """The scan as one regular expression over the whole text (quadratic on unclosed triple
    quotes, so for short texts only): what :func:`_strip` must give."""
    tokens = re.compile(r"""
        (?P<plain>[^"'\#]+)
      | (?P<mlb>\"\"\"(?:[^"\\]|\\.|"(?!""))*\"\"\"(?:"{0,2}))
      | (?P<mll>'''(?:[^']|'(?!''))*'''(?:'{0,2}))
      | (?P<open3>\"\"\"|''')
      | (?P<b>"(?:[^"\\\n]|\\.)*")
      | (?P<l>'[^'\n]*')
      | (?P<open>["'])
      | (?P<comment>\#[^\n]*)
    """, re.VERBOSE | re.DOTALL)
    out = []
    for m in tokens.finditer(text):
        if m.lastgroup == "plain":
            out.append(m.group())
        elif m.lastgroup in ("open", "open3"):
            break
        elif m.lastgroup != "comment":
            out.append("\n" * m.group().count("\n"))
    return "".join(out)


_PIECES = st.sampled_from(['a = ', 'b.c = ', '"""', "'''", '"', "'", '\\', '\n', '#', 'x',
                           '[t]\n', '{', '}', '1', '"k" = ', ' '])


@settings(max_examples=400, deadline=None, derandomize=True)
@given(st.lists(_PIECES, max_size=14).map("".join))
def test_the_scan_keeps_what_tomllib_parses_and_cuts_only_where_tomllib_fails(text):
    got = _strip(text)
    assert got.text == _reference_strip(text)
    assert got.visited <= 2 * len(text)
    if "ZZZ" not in _strip(text + "\nZZZ").text:   # the scan stopped at an unclosed string
        with pytest.raises(tomllib.TOMLDecodeError):
            tomllib.loads(text + "\nZZZ = 1")


def test_an_error_names_the_line_where_tomllib_stopped_and_cuts_the_key_it_quotes():
    with pytest.raises(TOMLError) as exc:
        load_toml('["line 99"]\n["line 99"]\n', source="x.toml")   # a key that reads "line 99"
    assert exc.value.line == 2 and str(exc.value).startswith("x.toml, line 2: invalid TOML")
    key = "k" * 400_000
    with pytest.raises(TOMLError) as exc:
        load_toml(f"[{key}]\n[{key}]\n", source="x.toml")
    message = str(exc.value)
    assert exc.value.line == 2 and len(message) < 1000
    assert "Cannot declare ('kkk" in message and "…(+" in message
    assert message.endswith("(at line 2, column 400002)")
