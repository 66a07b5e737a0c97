"""Result folders that are never seen half-written, and a lock against two writers.

A result folder (``<out>/<case>/sph``, ``.../foam``, ``.../report``, a stored baseline) is
written as a whole in a sibling work folder ``<name>.partial`` and put in place at the end by
:func:`swap_in`, so the folder holds the old complete result or the new complete one:

- with ``renameat2(RENAME_EXCHANGE)`` (Linux >= 3.15 on ext4, xfs, btrfs, tmpfs) the two
  folders trade places in one system call, so there is no moment without a complete result;
- elsewhere the old folder is renamed aside (``.<name>.old``), the new one renamed in. A
  process killed between the two renames leaves no ``<name>`` but a complete
  ``.<name>.old``, which :func:`recover` (called under the lock by the next writer) renames
  back.

After a swap the work folder holds the old result and is deleted; a writer killed before the
delete leaves it behind, and the next writer removes it. An interrupted run's work folder
(``<name>.partial``, holding its checkpoint) is what ``--resume`` continues.

The lock is ``fcntl.flock`` on ``.<name>.lock`` beside the folder: the kernel releases it when
the process dies, however it dies, so a killed run never leaves a stale lock. A second writer
is refused at once (:class:`Busy`, one line, exit 2). Locks are re-entrant within one thread
(``compare run`` takes them all first, then each adapter takes its own again).
"""
from __future__ import annotations

import ctypes
import errno
import fcntl
import os
import shutil
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from .case import CaseError
from .series import fsync_dir

# what an interrupted run of each code leaves in its work folder, and resumes from
RESUME_MARKERS = {"sph": "checkpoint.pkl", "foam": "case/foam_case.json"}

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
_held: dict[Path, tuple[int, int, int]] = {}  # lock path -> (fd, owner thread, depth)
_held_guard = threading.Lock()


class Busy(CaseError):
    """Another process is writing the same result folder (one line, exit 2)."""


def partial_of(target: Path) -> Path:
    """The work folder of ``target``: ``<parent>/<name>.partial``."""
    target = Path(target)
    return target.parent / f"{target.name}.partial"


def _lock_path(target: Path) -> Path:
    target = Path(target)
    return target.parent / f".{target.name}.lock"


def _old_of(target: Path) -> Path:
    target = Path(target)
    return target.parent / f".{target.name}.old"


def _acquire(path: Path, target: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                pid = os.pread(fd, 32, 0).decode(errors="replace").strip() or "?"
            finally:
                os.close(fd)
            raise Busy(f"{target} is being written by another run (pid {pid}); wait for it "
                       "to finish or use another --out") from None
        # the holder before us may have unlinked the file after we opened it: our lock is
        # then on a dead inode, and a third process could lock a new file at the same path
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
            return fd
        os.close(fd)


@contextmanager
def locked(*targets: Path) -> Iterator[None]:
    """Hold the write locks of ``targets`` (their parent folders are created).

    Raises
    ------
    Busy
        When another process (or thread) holds one of them; the ones taken are released.
    """
    taken: list[Path] = []
    made: list[Path] = []  # folders created for the lock files, removed again if left empty
    me = threading.get_ident()
    try:
        for target in targets:
            path = _lock_path(target).absolute()
            with _held_guard:
                if path in _held and _held[path][1] == me:
                    fd, owner, depth = _held[path]
                    _held[path] = (fd, owner, depth + 1)
                    taken.append(path)
                    continue
            made += [d for d in reversed(path.parents) if not d.exists()]
            path.parent.mkdir(parents=True, exist_ok=True)
            fd = _acquire(path, Path(target))
            with _held_guard:
                _held[path] = (fd, me, 1)
            taken.append(path)
        yield
    finally:
        for path in reversed(taken):
            with _held_guard:
                fd, owner, depth = _held[path]
                if depth > 1:
                    _held[path] = (fd, owner, depth - 1)
                    continue
                del _held[path]
            try:  # unlinked while still held: no one can take the old inode after us
                os.unlink(path)
            except OSError:
                pass
            os.close(fd)
        for d in reversed(made):  # a refused or failed start leaves no empty folder behind
            try:
                d.rmdir()
            except OSError:
                pass


def recover(target: Path) -> None:
    """Undo what a writer killed in the middle of :func:`swap_in` left (call under the lock).

    A missing ``target`` with a complete ``.<name>.old`` beside it (the fallback swap killed
    between its two renames) gets the old folder back; a leftover ``.<name>.old`` beside a
    present ``target`` is deleted.
    """
    target, old = Path(target), _old_of(target)
    if old.exists():
        if not target.exists():
            os.rename(old, target)
            fsync_dir(target.parent)
        else:
            shutil.rmtree(old, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically; False when the system cannot (the caller falls back)."""
    fn = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EPERM):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _sync_tree(root: Path) -> None:
    """fsync every file and folder under ``root``: what is swapped in survives a power cut
    (snapshots and OpenFOAM's files are written by other libraries, without fsync)."""
    for d, _, files in os.walk(root):
        for name in files:
            try:
                fd = os.open(os.path.join(d, name), os.O_RDONLY | os.O_NOFOLLOW)
            except OSError:  # a symbolic link or a file gone: nothing of ours to sync
                continue
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        fsync_dir(Path(d))


def swap_in(new: Path, target: Path) -> None:
    """Put the complete folder ``new`` in place of ``target`` (see the module docstring)."""
    new, target = Path(new), Path(target)
    _sync_tree(new)
    if target.exists() and _exchange(new, target):
        fsync_dir(target.parent)
        shutil.rmtree(new, ignore_errors=True)  # the old result, now under the work name
        return
    old = _old_of(target)
    shutil.rmtree(old, ignore_errors=True)
    if target.exists():
        os.rename(target, old)
    try:
        os.rename(new, target)
    except BaseException:
        if old.exists() and not target.exists():
            os.rename(old, target)
        raise
    fsync_dir(target.parent)
    shutil.rmtree(old, ignore_errors=True)


def find_partial(target: Path, marker: str) -> Path | None:
    """The folder an interrupted run of ``target`` can resume from (nothing is written).

    Its work folder when it holds ``marker`` (e.g. ``checkpoint.pkl``) and no ``run.json``;
    else ``target`` itself when it holds ``marker`` (a run interrupted before results were
    staged, or a finished OpenFOAM run to extend); else None. A work folder with a
    ``run.json`` is not resumed: it is a finished run that a kill kept from being swapped
    in, or, after the swap, the old result (the two cannot be told apart; both are dropped).
    """
    work = partial_of(target)
    if (work / marker).exists() and not (work / "run.json").exists():
        return work
    if (Path(target) / marker).exists():
        return Path(target)
    return None


@contextmanager
def writing(target: Path, resume_marker: str | None = None) -> Iterator[Path]:
    """Lock ``target``, give its work folder, and swap the work folder in on success.

    Parameters
    ----------
    target : Path
        The result folder.
    resume_marker : str, optional
        Resume: continue the interrupted run found by :func:`find_partial` with this marker.
        One found in ``target`` itself is moved to the work folder (copied when ``target``
        also holds a finished result, ``run.json``, which must survive until the new one
        is complete). None, or nothing found: the work folder starts empty.

    Yields
    ------
    Path
        The work folder to write the whole result into. When the block raises (a failure,
        Ctrl-C), the work folder is left as it is, for inspection or ``--resume``.
    """
    target = Path(target)
    work = partial_of(target)
    staging = work.with_name(f".{work.name}.copy")
    with locked(target):
        recover(target)
        shutil.rmtree(staging, ignore_errors=True)  # a copy a killed writer left unfinished
        found = find_partial(target, resume_marker) if resume_marker else None
        if found is None or found == target and work.exists():
            shutil.rmtree(work, ignore_errors=True)
        if found == target:
            if (target / "run.json").exists():
                shutil.copytree(target, staging, symlinks=True)
                (staging / "run.json").unlink()  # unfinished until its own run.json is written
                os.rename(staging, work)
            else:
                os.rename(target, work)
        work.mkdir(parents=True, exist_ok=True)
        yield work
        swap_in(work, target)
