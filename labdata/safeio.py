"""Reading untrusted files and writing store files: size limits, text checks, links, atomicity."""

from __future__ import annotations

import codecs
import errno
import os
import re
import stat
import tempfile
from pathlib import Path

from .schema import Problem

_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")

_WIDE_BOMS = ((codecs.BOM_UTF32_LE, "UTF-32"), (codecs.BOM_UTF32_BE, "UTF-32"),
              (codecs.BOM_UTF16_LE, "UTF-16"), (codecs.BOM_UTF16_BE, "UTF-16"))


def link_problem(path: Path, base: Path | None = None) -> str | None:
    """Why ``path`` may not be read as an input: a link on the way, or not a regular file.

    Every component from ``base`` (exclusive) down to ``path`` is checked with
    :func:`os.lstat`, so a link anywhere below ``base`` is refused, not only a link at the
    end.  Without ``base`` only ``path`` itself is checked.

    Parameters
    ----------
    path : pathlib.Path
    base : pathlib.Path, optional
        A folder ``path`` lies in (the ingested folder).

    Returns
    -------
    str or None
        ``"... is a symbolic link (refused)"``, ``"file not found"``, ``"not a regular
        file"``, or None when the path may be read.
    """
    path = Path(path)
    parts = [path]
    if base is not None:
        try:
            rel = path.relative_to(base)
        except ValueError:
            return "file lies outside the ingested folder"
        parts = [Path(base, *rel.parts[: i + 1]) for i in range(len(rel.parts))]
    for p in parts:
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            return "file not found"
        except OSError as exc:
            return f"cannot read: {exc.strerror or exc}"
        if stat.S_ISLNK(st.st_mode):
            what = "input file" if p == path else f"folder {p.name!r} on its path"
            return f"{what} is a symbolic link (refused)"
    if not stat.S_ISREG(st.st_mode):
        return "not a regular file"
    return None


def decode_bytes(data: bytes, filename: str, problems: list[Problem]) -> str | None:
    """Decode untrusted bytes as UTF-8 text, refusing binary content and wide encodings.

    Parameters
    ----------
    data : bytes
    filename : str
        For the problem records.
    problems : list of Problem
        Appended to.

    Returns
    -------
    str or None
        None when the bytes are not UTF-8 text.
    """
    for bom, name in _WIDE_BOMS:
        if data.startswith(bom):
            problems.append(Problem(filename, 1, None,
                                    f"{name} text (byte-order mark): save the file as UTF-8"))
            return None
    if b"\x00" in data:
        head = data[:64]
        if len(head) >= 4 and (head[1::2].count(0) > len(head) // 4
                               or head[0::2].count(0) > len(head) // 4):
            problems.append(Problem(filename, 1, None,
                                    "looks like UTF-16 text (every other byte is NUL): save the "
                                    "file as UTF-8"))
            return None
        line = data[: data.index(b"\x00")].count(b"\n") + 1
        problems.append(Problem(filename, line, None, "binary content (NUL byte): not a text file"))
        return None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        problems.append(Problem(filename, line, None,
                                f"not UTF-8 text (undecodable byte at offset {exc.start})"))
        return None
    m = _CONTROL.search(text)
    if m:
        line = text[: m.start()].count("\n") + 1
        problems.append(Problem(filename, line, None,
                                f"binary content (control character {ord(m.group()):#04x})"))
        return None
    return text


def has_control(text: str) -> bool:
    """Whether a text cell holds a control character (other than tab, LF, CR)."""
    return _CONTROL.search(text) is not None


def mount_identity(fd: int) -> tuple:
    """Which mount an open file or folder lies on: ``(mount id or None, device number)``.

    The mount id is Linux's (``mnt_id`` of ``/proc/self/fdinfo``): it tells a bind mount
    from the folder around it even when both lie on one filesystem, where the device
    number is the same.  Elsewhere only the device number is known (a mount of another
    filesystem differs in it).
    """
    mnt = None
    try:
        with open(f"/proc/self/fdinfo/{fd}", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("mnt_id:"):
                    mnt = int(line.split()[1])
                    break
    except (OSError, ValueError, IndexError):
        mnt = None
    return mnt, os.fstat(fd).st_dev


def other_mount(a: tuple, b: tuple) -> bool:
    """Whether two :func:`mount_identity` values are of different mounts."""
    if a[1] != b[1]:
        return True
    return a[0] is not None and b[0] is not None and a[0] != b[0]


class MountPointError(OSError):
    """A file or folder below the ingested folder is a mount point (``what`` names it)."""

    def __init__(self, what: str):
        super().__init__(errno.EXDEV, what)
        self.what = what


def _open_no_follow(path: Path, base: Path | None) -> int:
    """Open ``path`` for reading without following a symbolic link anywhere from ``base``
    (exclusive) down, or at ``path`` itself without ``base``: each folder is opened relative
    to the one above it with ``O_NOFOLLOW``, so a link swapped in after a check is refused
    at the open.  ``O_NONBLOCK``: a FIFO does not block the open.  Raises OSError (ELOOP
    for a link, ENOTDIR for a link to a folder on the way).

    With ``base``, every folder on the way and the file itself must lie on the mount of
    ``base`` (:func:`mount_identity`): a file or folder bind-mounted into the ingested
    folder brings in what lies elsewhere, as a link would, and raises
    :class:`MountPointError`.
    """
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0) \
        | getattr(os, "O_CLOEXEC", 0)
    if base is None or not hasattr(os, "O_DIRECTORY") or os.open not in os.supports_dir_fd:
        return os.open(path, flags)
    parts = Path(path).relative_to(base).parts
    fd = os.open(base, os.O_RDONLY | os.O_DIRECTORY | getattr(os, "O_CLOEXEC", 0))
    try:
        home = mount_identity(fd)
        for name in parts[:-1]:
            nxt = os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW
                          | getattr(os, "O_CLOEXEC", 0), dir_fd=fd)
            os.close(fd)
            fd = nxt
            if other_mount(mount_identity(fd), home):
                raise MountPointError(f"folder {name!r} on its path is a mount point")
        out = os.open(parts[-1], flags, dir_fd=fd)
        try:
            if other_mount(mount_identity(out), home):
                raise MountPointError("the file is a mount point")
        except BaseException:
            os.close(out)
            raise
        return out
    finally:
        os.close(fd)


def read_limited(path: Path, max_bytes: int, filename: str, problems: list[Problem], *,
                 base: Path | None = None, single_link: bool = False) -> bytes | None:
    """Read a file of at most ``max_bytes`` bytes; record a problem if it is larger.

    The file is opened without following symbolic links (none from ``base`` down, or none
    at ``path`` without it), refusing a file or folder below ``base`` that is a mount point
    (:func:`mount_identity`), and every check is made on the opened descriptor
    (:func:`os.fstat`), never on the path again, so nothing swapped in between a check and
    the read is read.

    Parameters
    ----------
    path : pathlib.Path
    max_bytes : int
        Size limit [bytes].
    filename : str
    problems : list of Problem
    base : pathlib.Path, optional
        The folder ``path`` lies in (an ingested folder): no component below it may be a
        link.
    single_link : bool
        Refuse a file with more than one hard link: a second name can make a file outside
        the ingested folder look like one inside it (input tables and their metadata).

    Returns
    -------
    bytes or None
    """
    try:
        fd = _open_no_follow(Path(path), base)
    except MountPointError as exc:
        problems.append(Problem(filename, None, None,
                                f"{exc.what} (mounted from elsewhere, refused: copy the "
                                "file into the folder instead)"))
        return None
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.EMLINK):
            why = "input file is a symbolic link (refused)"
        elif exc.errno == errno.ENOTDIR and base is not None:
            why = "a folder on its path is a symbolic link or not a folder (refused)"
        elif exc.errno == errno.ENOENT:
            why = "file not found"
        else:
            why = f"cannot read: {exc.strerror or exc}"
        problems.append(Problem(filename, None, None, why))
        return None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            problems.append(Problem(filename, None, None, "not a regular file"))
            return None
        if single_link and st.st_nlink > 1:
            problems.append(Problem(filename, None, None,
                                    f"the file has {st.st_nlink} hard links (refused: copy it "
                                    "into the folder instead of linking it)"))
            return None
        if st.st_size > max_bytes:
            problems.append(Problem(filename, None, None,
                                    f"file is {st.st_size} bytes, over the limit of "
                                    f"{max_bytes} bytes"))
            return None
        chunks, left = [], max_bytes + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        data = b"".join(chunks)
    except OSError as exc:
        problems.append(Problem(filename, None, None, f"cannot read: {exc.strerror or exc}"))
        return None
    finally:
        os.close(fd)
    if len(data) > max_bytes:  # grew while we looked
        problems.append(Problem(filename, None, None, f"file is over the limit of {max_bytes} bytes"))
        return None
    return data


def depth_within(obj, limit: int) -> bool:
    """Whether parsed JSON nests no deeper than ``limit`` arrays and objects.

    Walked with a stack, not recursion, so any depth is answered.

    Parameters
    ----------
    obj : object
        What :func:`json.loads` returned.
    limit : int
        Deepest nesting accepted (1: one array or object, of plain values).

    Returns
    -------
    bool
    """
    stack = [(obj, 1)]
    while stack:
        o, d = stack.pop()
        if isinstance(o, (dict, list)):
            if d > limit:
                return False
            stack.extend((v, d + 1) for v in (o.values() if isinstance(o, dict) else o))
    return True


def umask_mode(mode: int = 0o666) -> int:
    """``mode`` less the process's umask: the mode :func:`open` would give a new file
    (0o666) or :func:`os.mkdir` a new folder (0o777), for files made by :mod:`tempfile`,
    which makes them private (0o600 / 0o700) whatever the umask.

    Parameters
    ----------
    mode : int
        The permission bits before the umask.

    Returns
    -------
    int
    """
    try:   # Linux: read it without changing it (no window for another thread)
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return mode & ~int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    current = os.umask(0o022)
    os.umask(current)
    return mode & ~current


def atomic_write_bytes(path, data: bytes, prefix: str = ".") -> None:
    """Write a file atomically: temporary file in the same folder, fsync, :func:`os.replace`;
    the file gets the mode a new file gets under the user's umask (:func:`umask_mode`).

    Parameters
    ----------
    path : str or os.PathLike
    data : bytes
    prefix : str
        Start of the temporary file's name (``<prefix><name>.<random>.tmp``), so a caller
        can recognise and clean up temporaries left by a killed writer.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f"{prefix}{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, umask_mode(0o666))    # as any new file: the user's umask decides
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)


def atomic_write_text(path, text: str, prefix: str = ".", *, encoding: str = "utf-8") -> None:
    """:func:`atomic_write_bytes` of ``text`` encoded with ``encoding`` (newlines as given)."""
    atomic_write_bytes(path, text.encode(encoding), prefix)


def fsync_dir(path) -> None:
    """fsync a directory so a rename in it is durable (no-op where unsupported)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


__all__ = ["link_problem", "mount_identity", "other_mount", "MountPointError", "decode_bytes", "has_control", "read_limited", "depth_within",
           "atomic_write_bytes", "atomic_write_text", "umask_mode", "fsync_dir"]
