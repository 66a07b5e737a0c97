"""Result folders (compare.outdir): the write lock, the swap, and a run that dies at any write.

The crash test runs ``compare run --force`` over an old result in-process and, before every
call that changes the file system (open for writing, mkdir, rename, unlink, the exchange),
copies the case folder aside: that copy is what a process killed at that moment would leave.
Every copy must hold the old complete result or the new complete one, file for file.
"""
from __future__ import annotations

import builtins
import io
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from compare import baseline as B
from compare import cases, outdir
from compare.cli import main
from compare.outdir import Busy, locked, partial_of, recover, swap_in, writing

ROOT = Path(__file__).resolve().parent.parent
TINY = ["--case", "hydrostatic", "--code", "sph", "--t-end", "0.02", "--set", "sph.dx=0.01",
        "--set", "sph.threads=1", "--quiet"]


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _hold_lock(target: Path) -> subprocess.Popen:
    """Another process holding the write lock of ``target`` until killed."""
    code = ("import sys, time; from pathlib import Path; from compare.outdir import locked\n"
            "with locked(Path(sys.argv[1])):\n    print('held', flush=True)\n"
            "    time.sleep(600)\n")
    p = subprocess.Popen([sys.executable, "-c", code, str(target)], cwd=ROOT,
                         stdout=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert p.stdout.readline().strip() == "held"
    return p


def test_a_second_writer_is_refused_and_a_killed_one_releases(tmp_path, capsys):
    out = tmp_path / "runs"
    holder = _hold_lock(out / "hydrostatic" / "sph")
    try:
        before = sorted(p.name for p in (out / "hydrostatic").iterdir())
        rc = main(["run", *TINY, "--out", str(out)])
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1
        assert "being written by another run" in err and f"pid {holder.pid}" in err
        assert sorted(p.name for p in (out / "hydrostatic").iterdir()) == before  # nothing
        with pytest.raises(Busy):
            with locked(out / "hydrostatic" / "sph"):
                pass
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    # the kernel dropped the dead holder's lock: no stale lock, the next writer goes ahead
    with locked(out / "hydrostatic" / "sph"):
        pass
    assert not (out / "hydrostatic" / ".sph.lock").exists()


def test_locks_are_reentrant_in_one_thread_only(tmp_path):
    import threading
    t = tmp_path / "r"
    with locked(t):
        with locked(t, tmp_path / "s"):
            pass
        seen = []

        def other():
            try:
                with locked(t):
                    seen.append("got it")
            except Busy:
                seen.append("busy")
        th = threading.Thread(target=other)
        th.start()
        th.join()
        assert seen == ["busy"]
    assert not list(tmp_path.glob(".*.lock"))


@pytest.mark.parametrize("exchange", [True, False])
def test_swap_replaces_whole_folders(tmp_path, monkeypatch, exchange):
    if not exchange:
        monkeypatch.setattr(outdir, "_exchange", lambda a, b: False)
    dest, new = tmp_path / "sph", tmp_path / "new"
    dest.mkdir()
    (dest / "old.txt").write_text("old")
    new.mkdir()
    (new / "new.txt").write_text("new")
    swap_in(new, dest)
    assert _files(dest) == {"new.txt": b"new"} and not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sph"]


def test_recover_puts_back_the_old_folder_of_an_interrupted_swap(tmp_path):
    # the fallback swap killed between its two renames: no sph/, a complete .sph.old/
    old = tmp_path / ".sph.old"
    old.mkdir()
    (old / "run.json").write_text("{}")
    recover(tmp_path / "sph")
    assert _files(tmp_path / "sph") == {"run.json": b"{}"} and not old.exists()


def test_a_failed_write_keeps_the_old_result_and_leaves_the_partial_one(tmp_path):
    dest = tmp_path / "sph"
    with writing(dest) as w:
        (w / "run.json").write_text("old")
    with pytest.raises(RuntimeError):
        with writing(dest) as w:
            (w / "run.json").write_text("half")
            raise RuntimeError("blew up")
    assert _files(dest) == {"run.json": b"old"}
    assert _files(partial_of(dest)) == {"run.json": b"half"}  # for inspection
    with writing(dest) as w:  # the next run starts over in a clean work folder
        assert not any(w.iterdir())
        (w / "run.json").write_text("new")
    assert _files(dest) == {"run.json": b"new"} and not partial_of(dest).exists()


class _Recorder:
    """Copies ``watch`` aside before every file-system change made through Python."""

    def __init__(self, watch: Path, dest: Path):
        self.watch, self.dest, self.n, self.busy = watch, dest, 0, False

    def snap(self) -> None:
        if self.busy or not self.watch.exists():
            return
        self.busy = True
        try:
            self.n += 1
            shutil.copytree(self.watch, self.dest / f"{self.n:04d}", symlinks=True)
        finally:
            self.busy = False

    def install(self, mp: pytest.MonkeyPatch) -> None:
        def wrap(fn, writes=lambda *a, **k: True):
            def inner(*a, **k):
                if writes(*a, **k):
                    self.snap()
                return fn(*a, **k)
            return inner

        def open_writes(file, mode="r", *a, **k):
            return any(c in mode for c in "wax+")

        def os_open_writes(path, flags, *a, **k):
            return bool(flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT))

        for name in ("replace", "rename", "unlink", "rmdir", "mkdir"):
            mp.setattr(os, name, wrap(getattr(os, name)))
        mp.setattr(os, "open", wrap(os.open, os_open_writes))
        mp.setattr(builtins, "open", wrap(builtins.open, open_writes))
        mp.setattr(io, "open", wrap(io.open, open_writes))
        mp.setattr(outdir, "_exchange", wrap(outdir._exchange))


@pytest.mark.parametrize("exchange", [True, False])
def test_a_run_killed_at_any_write_leaves_the_old_or_the_new_result(tmp_path, monkeypatch,
                                                                    exchange):
    out = tmp_path / "runs"
    assert main(["run", *TINY, "--out", str(out)]) == 0
    case_dir = out / "hydrostatic"
    old = _files(case_dir / "sph")
    rec = _Recorder(case_dir, tmp_path / "snaps")
    with monkeypatch.context() as mp:
        if not exchange:
            mp.setattr(outdir, "_exchange", lambda a, b: False)
        rec.install(mp)
        assert main(["run", *TINY, "--out", str(out), "--force", "--set",
                     "run.output_interval=0.005"]) == 0
    new = _files(case_dir / "sph")
    assert new != old and rec.n > 10
    swaps_seen = set()
    for snap in sorted((tmp_path / "snaps").iterdir()):
        recover(snap / "sph")  # what the next run does first, under the lock
        got = _files(snap / "sph")
        assert got in (old, new), snap.name
        swaps_seen.add(got == new)
        assert not [p for p in snap.iterdir()
                    if p.name not in ("sph", "sph.partial", ".sph.lock")], snap.name
    assert swaps_seen == {False, True}  # kills before and after the swap were both seen


def test_baseline_store_killed_at_any_write_leaves_the_old_or_the_new(tmp_path, monkeypatch):
    run_dir = tmp_path / "run"
    case = cases.get("hydrostatic", {"run.t_end": 0.02, "sph.dx": 0.01, "sph.threads": 1})
    from compare.sph_adapter import run_case
    run_case(case, run_dir, progress=False)
    store = tmp_path / "store"
    dest = B.store(case, "sph", run_dir, {"run.t_end": 0.02}, root=store)
    old = _files(dest)
    rec = _Recorder(store / "hydrostatic", tmp_path / "snaps")
    time.sleep(1.1)  # the new baseline.json differs by its time stamp
    with monkeypatch.context() as mp:
        rec.install(mp)
        B.store(case, "sph", run_dir, {"run.t_end": 0.02}, root=store)
    new = _files(dest)
    assert new != old and rec.n > 3
    for snap in sorted((tmp_path / "snaps").iterdir()):
        recover(snap / "sph")
        assert _files(snap / "sph") in (old, new), snap.name


def test_resume_takes_an_interrupted_work_folder_never_a_finished_one(tmp_path):
    marker = outdir.RESUME_MARKERS["foam"]
    dest, work = tmp_path / "foam", partial_of(tmp_path / "foam")
    (work / "case").mkdir(parents=True)
    (work / marker).write_text("{}")
    assert outdir.find_partial(dest, marker) == work
    # a finished run a kill kept from its swap, or the old result after one: not resumed
    (work / "run.json").write_text("{}")
    assert outdir.find_partial(dest, marker) is None


def test_extending_a_finished_run_keeps_it_until_the_longer_one_is_done(tmp_path):
    marker = outdir.RESUME_MARKERS["foam"]
    dest = tmp_path / "foam"
    (dest / "case").mkdir(parents=True)
    (dest / marker).write_text("{}")
    (dest / "run.json").write_text("old")
    before = _files(dest)
    with pytest.raises(KeyboardInterrupt):
        with writing(dest, marker) as w:
            assert w == partial_of(dest) and (w / marker).exists()
            assert not (w / "run.json").exists()  # a copy, unfinished until its own run.json
            (w / "case" / "0.5").write_text("more")
            raise KeyboardInterrupt
    assert _files(dest) == before
    with writing(dest, marker) as w:  # the interrupted extension is what --resume continues
        assert (w / "case" / "0.5").read_text() == "more"
        (w / "run.json").write_text("new")
    assert _files(dest)["run.json"] == b"new" and "case/0.5" in _files(dest)
