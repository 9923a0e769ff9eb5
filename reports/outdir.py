"""Output folders written whole or not at all, and replaced only when they are the same
command's earlier output.

A command writes into a fresh hidden sibling ``.<name>.incomplete-<pid>-<random>`` and
renames it to ``<name>`` only when every file is written (:func:`staged_folder`), so a folder
under the final name is always complete.  An exception or Ctrl-C removes the temporary
folder; after ``kill -9`` or a power cut it stays behind under its ``.incomplete`` name,
which no reader mistakes for a result (delete it at leisure).

Each output folder holds a marker file, :data:`MARKER` (``.slumplab-output.json``), written
last into the temporary folder: the command that wrote the folder and the names of the files
it wrote.  An existing ``<name>`` is replaced only when it is an empty folder, or when its
marker names the same command and every entry beside the marker is a regular file the
marker lists: an earlier output, recognised by what it says it is, not by a guess from file
names.  A folder without a marker (a user's own files, a ``report.md`` written by hand, an
output of an older slumplab), one of another command, or one with files added or replaced by
folders or links is refused with a message naming what is in the way.  The old folder is
renamed aside, the new one renamed in, and the old one deleted, so no moment shows a mixture
of two runs.  Renames use :func:`os.replace` onto a name that does not exist, which is
atomic on POSIX and Windows within one file system (the temporary folder is a sibling,
hence on the same one).
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import stat
from pathlib import Path

#: The marker file of every output folder (see the module docstring).
MARKER = ".slumplab-output.json"
#: Largest marker read [bytes].
MAX_MARKER_BYTES = 64 * 1024
#: Most file names a marker may list.
MAX_MARKER_FILES = 1000


class OutputFolderError(ValueError):
    """The output path exists and is not an earlier output of the same command, or cannot
    be written."""


def _listing(names) -> str:
    names = sorted(names)
    shown = ", ".join(repr(n[:60]) for n in names[:5])
    return shown + (f" and {len(names) - 5} more" if len(names) > 5 else "")


def _final(out) -> Path:
    """``out`` as an absolute path whose last part is a folder name."""
    if not str(out).strip():
        raise OutputFolderError("an empty folder name")
    path = Path(os.path.abspath(out))
    if path.name in ("", ".", ".."):
        raise OutputFolderError(f"{out} does not name a folder")
    return path


def _read_marker(path: Path) -> dict:
    """The marker's content; :class:`OutputFolderError` unless it is a small regular file
    holding a JSON table with a command and a list of file names."""
    flags = (os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
             | getattr(os, "O_BINARY", 0))
    bad = OutputFolderError(f"{path.parent} has a damaged {MARKER}; remove the folder or "
                            "choose a new one")
    try:
        if stat.S_ISLNK(os.lstat(path).st_mode):
            raise bad
        fd = os.open(path, flags)
    except OSError:
        raise bad from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_MARKER_BYTES:
            raise bad
        data = os.read(fd, MAX_MARKER_BYTES + 1)
    except OSError:
        raise bad from None
    finally:
        os.close(fd)
    try:
        marker = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise bad from None
    files = marker.get("files") if isinstance(marker, dict) else None
    if (not isinstance(marker, dict) or not isinstance(marker.get("command"), str)
            or not isinstance(files, list) or len(files) > MAX_MARKER_FILES
            or not all(isinstance(f, str) for f in files)):
        raise bad
    return marker


def check_replaceable(out, command: str) -> None:
    """Raise :class:`OutputFolderError` unless ``out`` is absent, an empty folder or an
    earlier output of ``command`` (see the module docstring); call it before any long work.

    Parameters
    ----------
    out : path
        The output folder.
    command : str
        The subcommand, e.g. ``"validate"``.
    """
    out = _final(out)
    try:
        st = os.lstat(out)
    except (FileNotFoundError, NotADirectoryError):    # absent (a parent may be a file)
        return
    except OSError as exc:
        raise OutputFolderError(f"cannot examine {out}: {exc.strerror or exc}") from None
    if stat.S_ISLNK(st.st_mode):
        raise OutputFolderError(f"{out} exists and is a symbolic link; choose a new folder")
    if not stat.S_ISDIR(st.st_mode):
        raise OutputFolderError(f"{out} exists and is not a folder")
    try:
        entries = os.listdir(out)
    except OSError as exc:
        raise OutputFolderError(f"cannot list {out}: {exc.strerror or exc}") from None
    if not entries:
        return
    if MARKER not in entries:
        raise OutputFolderError(
            f"{out} exists and is not an earlier output of 'slumplab {command}' (it has no "
            f"{MARKER}; it holds {_listing(entries)}); choose a new folder or remove it")
    marker = _read_marker(out / MARKER)
    if marker["command"] != command:
        raise OutputFolderError(
            f"{out} is an output of 'slumplab {marker['command'][:40]}', not of 'slumplab "
            f"{command}'; choose a new folder")
    listed = set(marker["files"])
    foreign = []
    for name in entries:
        if name == MARKER:
            continue
        if name not in listed:
            foreign.append(name)
            continue
        try:
            kind = os.lstat(out / name).st_mode
        except OSError:
            kind = 0
        if not stat.S_ISREG(kind):
            foreign.append(name)
    if foreign:
        raise OutputFolderError(
            f"{out} holds entries that are not this command's output ({_listing(foreign)}: "
            "added later, or not regular files); choose a new folder")


def prepare_output(out, command: str) -> Path:
    """Everything about ``out`` that can be checked before the work: it may be replaced
    (:func:`check_replaceable`), its parent folder exists (created if needed) and can be
    written.

    Returns
    -------
    pathlib.Path
        ``out`` as an absolute path.

    Raises
    ------
    OutputFolderError
    """
    path = _final(out)
    check_replaceable(path, command)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFolderError(f"cannot create the folder {out}: "
                                f"{exc.strerror or exc}") from None
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise OutputFolderError(f"cannot create the folder {out}: {path.parent} is not "
                                "writable")
    return path


def _write_marker(folder: Path, command: str) -> None:
    files = sorted(p.name for p in folder.iterdir() if p.name != MARKER)
    text = json.dumps({"command": command, "files": files,
                       "note": "written by slumplab: this folder may be replaced by the "
                               "next run of the same command"}, indent=1)
    (folder / MARKER).write_text(text + "\n", encoding="utf-8")


@contextlib.contextmanager
def staged_folder(out, command: str):
    """Context manager yielding a temporary folder that becomes ``out`` on success.

    Parameters
    ----------
    out : path
        The final folder.
    command : str
        The subcommand writing it: the marker names it, and an existing ``out`` is
        replaced only when it is an earlier output of the same command.
    """
    final = _final(out)
    check_replaceable(final, command)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.incomplete-{os.getpid()}-{secrets.token_hex(4)}")
    tmp.mkdir()
    try:
        yield tmp
        _write_marker(tmp, command)
        check_replaceable(final, command)          # nothing appeared there meanwhile
        if os.path.lexists(final):
            old = final.with_name(f".{final.name}.old-{os.getpid()}-{secrets.token_hex(4)}")
            os.replace(final, old)
            os.replace(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


__all__ = ["MARKER", "OutputFolderError", "check_replaceable", "prepare_output",
           "staged_folder"]
