"""The one TOML reader of slumplab: bounded, so that a small hostile file cannot exhaust memory.

:mod:`tomllib` is correct but not defensive: a dotted key of ``n`` parts costs it memory
that grows like ``n**2`` (docs/performance.md, "Bounded TOML reading") and arrays or inline tables nested a
thousand deep end in a :class:`RecursionError`.  :func:`load_toml` therefore first scans the
text cheaply, in one pass (strings and comments skipped, then counts and one regular
expression), and refuses, before :mod:`tomllib` sees it, a file that is

* larger than ``max_bytes`` (default 1 MiB),
* holds more than ``max_keys`` keys (``=`` signs and table headers; default 10,000),
* has a key of more than ``max_key_parts`` dotted parts (default 32), or
* nests arrays and inline tables more than ``max_depth`` deep (default 32).

Every TOML file the project reads (experiment.toml, sidecars, dataset.toml, scene files,
tolerance files) goes through :func:`load_toml`.
"""

from __future__ import annotations

import os
import sys
import re
import tomllib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .schema import MAX_ECHO, shorten

DEFAULT_MAX_BYTES = 1 << 20
DEFAULT_MAX_KEYS = 10_000
DEFAULT_MAX_KEY_PARTS = 32
DEFAULT_MAX_DEPTH = 32

# The scan of strings and comments (:func:`_strip`): a run of code up to the next opener,
# then the body of what that opener starts, matched from just after the opener.  Each
# pattern is matched once, where the previous match ended, and none can match a span in
# two ways, so the scan reads the text once.
_CODE = re.compile(r"""[^"'#]*""")
_BODY = {
    '"""': re.compile(r'(?:[^"\\]|\\.|"(?!""))*"""(?:"{0,2})', re.DOTALL),  # multi-line basic
    "'''": re.compile(r"(?:[^']|'(?!''))*'''(?:'{0,2})", re.DOTALL),        # multi-line literal
    '"': re.compile(r'(?:[^"\\\n]|\\.)*"', re.DOTALL),                      # basic string
    "'": re.compile(r"[^'\n]*'"),                                            # literal string
    "#": re.compile(r"[^\n]*"),                                              # comment
}


class _Stripped(NamedTuple):
    """What :func:`_strip` returns.

    Attributes
    ----------
    text : str
        The input with strings and comments removed (their newlines kept), cut at an
        unterminated string.
    visited : int
        The work of the scan: for each match, the characters from where it started to where
        it stopped (the end of the input for one that failed), plus each skipped string
        once more for its newlines.  Never more than twice the length of the input.
    """

    text: str
    visited: int


class TOMLError(tomllib.TOMLDecodeError):
    """A TOML file that is invalid or over a limit; the message names the file and line.

    A subclass of :class:`tomllib.TOMLDecodeError` (and so of :class:`ValueError`).

    Attributes
    ----------
    source : str
    line : int or None
    reason : str
        The message without the file and line.
    """

    def __init__(self, source: str, line: int | None, reason: str):
        self.source, self.line, self.reason = source, line, reason
        where = f"{source}, line {line}" if line is not None else source
        super().__init__(f"{where}: {reason}")


#: The end of a :mod:`tomllib` message: where it stopped.
_POSITION = re.compile(r" \(at (?:line (\d+), column \d+|end of document)\)")

#: Every byte but the key syntax ``. = , [ ] { }`` and newline (deleted before the dot count).
_NOT_KEY_SYNTAX = bytes(b for b in range(256) if b not in b".=,[]{}\n")


def _strip(text: str) -> _Stripped:
    """The text with strings and comments removed (their newlines kept), cut at an
    unterminated string (where :mod:`tomllib` stops too).

    One forward pass: a run of code, then the string or comment that its next character
    opens, matched whole from just after the opener.  A string that never closes ends the
    scan, a triple-quoted one included: :mod:`tomllib` refuses the file at that opener
    (a value cannot start there, and a quoted key cannot be followed by a quote), so nothing
    after it needs checking.  (Reading an unclosed triple quote as an empty string and a
    quote instead, and scanning on, would make every later one search to the end of the
    text again: quadratic.)

    Parameters
    ----------
    text : str

    Returns
    -------
    _Stripped
    """
    out: list[str] = []
    pos, end, visited = 0, len(text), 0
    while pos < end:
        m = _CODE.match(text, pos)                  # always matches, possibly empty
        out.append(m.group())
        visited += m.end() - pos
        pos = m.end()
        if pos == end:
            break
        opener = text[pos:pos + 3] if text.startswith(('"""', "'''"), pos) else text[pos]
        body = _BODY[opener].match(text, pos + len(opener))
        if body is None:                            # an unterminated string: cut here
            visited += end - pos
            break
        visited += body.end() - pos
        if opener != "#":
            out.append("\n" * text.count("\n", pos, body.end()))
            visited += body.end() - pos
        pos = body.end()
    return _Stripped("".join(out), visited)


def _scan(text: str, source: str, max_keys: int, max_key_parts: int, max_depth: int) -> None:
    """Refuse what would make :mod:`tomllib` expensive; C-speed operations only."""
    bare = _strip(text).text

    def line(pos):
        return bare.count("\n", 0, pos) + 1

    # keys: '=' signs and table headers
    keys = bare.count("=") + len(re.findall(r"^[ \t]*\[", bare, re.MULTILINE))
    if keys > max_keys:
        raise TOMLError(source, None, f"{keys} keys, more than {max_keys} (refused before "
                                      "parsing)")
    # dotted parts of one key: a run of dots with no '=', ',', bracket or newline between
    raw = bare.encode("utf-8", "surrogatepass")
    if b"." * max_key_parts in raw.translate(None, _NOT_KEY_SYNTAX):
        m = re.search(r"(?:\.[^=,\[\]{}\n.]*){%d}" % max_key_parts, bare)
        raise TOMLError(source, line(m.start()) if m else None,
                        f"a key of more than {max_key_parts} dotted parts (refused before "
                        "parsing)")
    # nesting of arrays and inline tables (a table header counts as one level)
    code = np.frombuffer(raw, dtype=np.uint8)
    step = (np.isin(code, (0x5B, 0x7B)).astype(np.int32)
            - np.isin(code, (0x5D, 0x7D)).astype(np.int32))
    if step.any():
        depth = np.cumsum(step)
        deep = np.flatnonzero(depth > max_depth + 1)
        if deep.size:
            where = raw[: deep[0]].count(b"\n") + 1
            raise TOMLError(source, int(where), f"arrays or inline tables nested more than "
                                                f"{max_depth} deep (refused before parsing)")


def load_toml(data, *, source: str | None = None, max_bytes: int = DEFAULT_MAX_BYTES,
              max_keys: int = DEFAULT_MAX_KEYS, max_key_parts: int = DEFAULT_MAX_KEY_PARTS,
              max_depth: int = DEFAULT_MAX_DEPTH) -> dict:
    """Parse TOML from untrusted input within fixed bounds.

    Parameters
    ----------
    data : str, bytes or os.PathLike
        TOML text, UTF-8 bytes, or the path of a file (a :class:`pathlib.Path` or other
        path-like object; a ``str`` is always TOML text).
    source : str, optional
        Name of the input in messages (default: the path, else ``"<toml>"``).
    max_bytes : int
        Size limit [bytes].
    max_keys, max_key_parts, max_depth : int
        Limits on the number of keys, the dotted parts of one key and the nesting depth of
        arrays and inline tables.

    Returns
    -------
    dict

    Raises
    ------
    TOMLError
        When the input is over a limit, not UTF-8, unreadable or invalid TOML.
    """
    if isinstance(data, os.PathLike):
        path = Path(data)
        source = source or str(path)
        try:
            size = path.stat().st_size
            if size > max_bytes:
                raise TOMLError(source, None, f"file is {size} bytes, over the limit of "
                                              f"{max_bytes} bytes")
            with open(path, "rb") as fh:
                data = fh.read(max_bytes + 1)
        except OSError as exc:
            raise TOMLError(source, None, f"cannot read: {exc.strerror or exc}") from None
    source = source or "<toml>"
    if isinstance(data, (bytes, bytearray)):
        if len(data) > max_bytes:
            raise TOMLError(source, None, f"file is over the limit of {max_bytes} bytes")
        try:
            data = bytes(data).decode("utf-8")
        except UnicodeDecodeError as exc:
            line = bytes(data)[: exc.start].count(b"\n") + 1
            raise TOMLError(source, line, f"not UTF-8 text (undecodable byte at offset "
                                          f"{exc.start})") from None
    if not isinstance(data, str):
        raise TypeError(f"load_toml wants TOML text, bytes or a path, not {type(data).__name__}")
    if len(data.encode("utf-8", "surrogatepass")) > max_bytes:
        raise TOMLError(source, None, f"text is over the limit of {max_bytes} bytes")
    _scan(data, source, max_keys, max_key_parts, max_depth)
    try:
        return tomllib.loads(data)
    except tomllib.TOMLDecodeError as exc:
        # tomllib's message may quote a key in full; its position comes last
        msg = str(exc)
        cut = msg.rfind(" (at ")
        at = _POSITION.fullmatch(msg, cut) if cut >= 0 else None
        head, tail = (msg[:cut], msg[cut:]) if at else (msg, "")
        line = int(at.group(1)) if at and at.group(1) else None
        raise TOMLError(source, line, f"invalid TOML: {shorten(head, 2 * MAX_ECHO)}{tail}") \
            from None
    except ValueError as exc:
        # Python's limit on reading a decimal integer (sys.get_int_max_str_digits); tomllib
        # lets it through as it is
        if "integer string conversion" not in str(exc):
            raise
        limit = sys.get_int_max_str_digits()
        long_run = re.search(rf"[0-9_]{{{limit + 1},}}", data)
        line = data.count("\n", 0, long_run.start()) + 1 if long_run else None
        raise TOMLError(source, line, f"an integer of more than {limit} digits (give the "
                                      "number as a string with its unit, or fewer "
                                      "digits)") from None
    except RecursionError:  # the scan bounds nesting; this is the last line of defence
        raise TOMLError(source, None, "nested too deeply to parse") from None


__all__ = ["load_toml", "TOMLError", "DEFAULT_MAX_BYTES", "DEFAULT_MAX_KEYS",
           "DEFAULT_MAX_KEY_PARTS", "DEFAULT_MAX_DEPTH"]
