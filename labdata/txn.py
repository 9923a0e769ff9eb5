"""Crash-safe replacement of one experiment folder in a user store.

A new version of ``<store>/experiments/<id>/`` is built complete in
``<store>/.staging/<txn>/new/`` (same filesystem, every file fsynced), a journal naming the
target and the history slot is written, the previous version (if any) is renamed to
``<store>/.history/<id>/<timestamp>/`` and the new one renamed into place (a saved friction
parameter set, ``<store>/friction_sets/<name>/``, goes the same way, its previous versions
to ``<store>/.history/.friction_sets/<name>/``).  Renames within
one filesystem are atomic, so at every instant the store holds either the old or the new
version, except between the two renames; :func:`recover` (run by every ingest under the
store lock, see :meth:`labdata.store.Store.writing`) finds such a half-done transaction by
its journal and puts the old version back, and :func:`interrupted` lets a reader find the
old version without writing anything.  An exception during :func:`commit` rolls back at once.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from datetime import datetime, timezone
from pathlib import Path

from .safeio import fsync_dir, umask_mode

EXPERIMENTS = "experiments"
STAGING = ".staging"
HISTORY = ".history"
JOURNAL = "journal.json"


def timestamp() -> str:
    """UTC time stamp usable as a folder name, e.g. ``20240131T120000123456Z``."""
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")


def new_staging(root: Path) -> Path:
    """Create an empty transaction folder ``<root>/.staging/<txn>/`` and return it."""
    (root / STAGING).mkdir(parents=True, exist_ok=True)
    path = Path(tempfile.mkdtemp(prefix="txn-", dir=root / STAGING))
    os.chmod(path, umask_mode(0o777))   # renamed into the store: readable as the umask says
    return path


def fsync_tree(path: Path) -> None:
    """fsync every file and folder under ``path`` (and ``path`` itself)."""
    for dirpath, _dirs, files in os.walk(path):
        for name in files:
            with open(os.path.join(dirpath, name), "rb") as fh:
                os.fsync(fh.fileno())
        fsync_dir(dirpath)


def _remove_empty_parents(path: Path, stop: Path) -> None:
    path = path.resolve()
    stop = stop.resolve()
    while path != stop and stop in path.parents:
        try:
            path.rmdir()
        except OSError:
            return
        path = path.parent


def copy_version(old: Path, new: Path) -> None:
    """Copy an experiment folder to start its next version; a link inside it is refused."""
    for dirpath, dirs, files in os.walk(old):
        for name in dirs + files:
            if os.path.islink(os.path.join(dirpath, name)):
                raise ValueError(f"{os.path.join(dirpath, name)}: a symbolic link inside the "
                                 "store (refused; remove it)")
    shutil.copytree(old, new, symlinks=False)


def discard(root: Path, txn: Path) -> None:
    """Delete an uncommitted transaction folder."""
    shutil.rmtree(txn, ignore_errors=True)
    _remove_empty_parents(root / STAGING, root)


def interrupted(root: Path) -> list[tuple[Path, Path]]:
    """(target, kept previous version) of every transaction killed between its two renames.

    Read-only: nothing is changed (that is :func:`recover`'s job, under the store lock).
    """
    staging = root / STAGING
    out = []
    if not staging.is_dir():
        return out
    for t in sorted(staging.iterdir()):
        try:
            journal = json.loads((t / JOURNAL).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if (t / "new").exists() and isinstance(journal, dict) and journal.get("history"):
            target, kept = root / journal["target"], root / journal["history"]
            inside = kept.resolve().is_relative_to((root / HISTORY).resolve())
            if inside and not target.exists() and kept.exists():
                out.append((target, kept))
    return out


def history_folder(root: Path, name: str, section: str = EXPERIMENTS) -> Path:
    """Where the previous versions of ``<root>/<section>/<name>`` are kept.

    ``<root>/.history/<id>/`` for an experiment, ``<root>/.history/.<section>/<name>/`` for
    another section (a leading dot no experiment id may have, so the two never meet).
    """
    if section == EXPERIMENTS:
        return root / HISTORY / name
    return root / HISTORY / f".{section}" / name


def commit(root: Path, exp_id: str, txn: Path, section: str = EXPERIMENTS) -> Path | None:
    """Swap ``txn/new`` in as ``<root>/<section>/<exp_id>``, keeping the old version.

    Parameters
    ----------
    root : pathlib.Path
        The user store.
    exp_id : str
        A validated experiment id (or saved parameter-set name).
    txn : pathlib.Path
        Transaction folder from :func:`new_staging` holding the complete ``new`` folder.
    section : str
        The store folder holding the versions: ``experiments`` (default) or
        ``friction_sets`` (saved friction parameter sets, :mod:`labdata.paramsets`).

    Returns
    -------
    pathlib.Path or None
        Where the previous version was moved (under ``.history``), or None if there was none.
    """
    new = txn / "new"
    fsync_tree(new)
    target = root / section / exp_id
    history = None
    if target.exists():
        stamp = timestamp()
        kept = history_folder(root, exp_id, section)
        history = kept / stamp
        n = 0
        while history.exists():
            n += 1
            history = kept / f"{stamp}-{n}"
    journal = {"target": str(target.relative_to(root)),
               "history": str(history.relative_to(root)) if history else None}
    jpath = txn / JOURNAL
    with open(jpath, "w", encoding="utf-8") as fh:
        json.dump(journal, fh)
        fh.flush()
        os.fsync(fh.fileno())
    fsync_dir(txn)
    moved_old = False
    try:
        (root / section).mkdir(parents=True, exist_ok=True)
        if history is not None:
            history.parent.mkdir(parents=True, exist_ok=True)
            os.rename(target, history)
            moved_old = True
            fsync_dir(history.parent)
        os.rename(new, target)
        fsync_dir(target.parent)
    except BaseException:
        rollback(root, txn, target, history if moved_old else None)
        raise
    shutil.rmtree(txn, ignore_errors=True)
    _remove_empty_parents(root / STAGING, root)
    fsync_dir(root)
    return history


def rollback(root: Path, txn: Path, target: Path, history: Path | None) -> None:
    """Undo a transaction whose new version is not in place: restore the old version."""
    if history is not None and history.exists() and not target.exists():
        os.rename(history, target)
        fsync_dir(target.parent)
        _remove_empty_parents(history.parent, root)
    shutil.rmtree(txn, ignore_errors=True)
    _remove_empty_parents(root / STAGING, root)


def recover(root: Path) -> list[str]:
    """Finish or undo every interrupted transaction in a store.

    A transaction whose new folder is still staged never completed: the old version is
    restored if it had been moved away, and the staging is deleted.  One whose new folder
    is gone had completed: only its journal is removed.

    Parameters
    ----------
    root : pathlib.Path

    Returns
    -------
    list of str
        One line per transaction found.
    """
    staging = root / STAGING
    if not staging.is_dir():
        return []
    done = []
    for txn in sorted(staging.iterdir()):
        jpath = txn / JOURNAL
        journal = None
        if jpath.is_file():
            try:
                journal = json.loads(jpath.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                journal = None
        if journal is None or (txn / "new").exists():
            if journal and journal.get("history"):
                target = root / journal["target"]
                history = root / journal["history"]
                if history.exists() and not target.exists():
                    os.rename(history, target)
                    _remove_empty_parents(history.parent, root)
                    done.append(f"restored {journal['target']} from an interrupted ingest")
            done.append(f"discarded unfinished ingest {txn.name}")
        else:
            done.append(f"completed ingest {txn.name}")
        shutil.rmtree(txn, ignore_errors=True)
    _remove_empty_parents(staging, root)
    return done


__all__ = ["EXPERIMENTS", "STAGING", "HISTORY", "timestamp", "new_staging", "commit",
           "history_folder",
           "rollback", "recover", "fsync_tree", "copy_version", "discard", "interrupted"]
