"""Kill real ``compare run`` processes at random moments (SIGKILL and SIGTERM): the result
folder holds the old complete result or the new complete one, never a mix; ``--resume``
after a SIGTERM finishes the run.

Each process pays Python's imports and numba's cache load (about 5 s here on a warm cache,
most of it before the first step), so the kill times are drawn around the measured length of
a whole run, where the run and its writes happen. The exhaustive version (a kill before every
single file-system call) is in-process: tests/test_outdir.py.
"""
from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from compare.outdir import recover
from compare.series import read_csv

ROOT = Path(__file__).resolve().parent.parent
ARGS = ["run", "--case", "hydrostatic", "--code", "sph", "--set", "sph.dx=0.01", "--set",
        "sph.threads=1", "--quiet"]
KILLS = 6


def _start(out: Path, *extra: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen([sys.executable, "-m", "compare", *ARGS, "--out", str(out), *extra],
                            cwd=out.parent, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _files(d: Path) -> dict[str, bytes]:
    return {str(p.relative_to(d)): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def _complete(d: Path) -> dict:
    """run.json of a complete result in ``d`` (asserts it is one, consistent with its series)."""
    names = {p.name for p in d.iterdir()}
    assert {"run.json", "series.csv", "final.vtu"} <= names and "checkpoint.pkl" not in names
    meta = json.loads((d / "run.json").read_text())
    s = read_csv(d / "series.csv")
    assert len(s) > 0 and abs(s.time.max() - meta["t_end"]) < 0.011  # output every 0.01 s
    return meta


@pytest.mark.slow
def test_runs_killed_at_random_moments_never_mix_results(tmp_path):
    seed = int(time.time())
    rnd = random.Random(seed)
    out = tmp_path / "runs"
    res = out / "hydrostatic" / "sph"
    p = _start(out, "--t-end", "0.02")  # may compile the kernels (minutes, on a cold cache)
    assert p.wait(timeout=900) == 0, p.stderr.read()
    # timed on a warm cache: kill delays scaled by a compiling run would mostly land after
    # the runs they aim at had ended (seen: 450 s of such waits on a cold CI cache)
    t0 = time.monotonic()
    p = _start(out, "--t-end", "0.02", "--force")
    assert p.wait(timeout=300) == 0, p.stderr.read()
    whole = time.monotonic() - t0
    old = _files(res)
    old_hash = _complete(res)["case_hash"]
    new_hash = None
    outcomes = []
    for k in range(KILLS):
        sig = signal.SIGKILL if k % 2 == 0 else signal.SIGTERM
        delay = rnd.uniform(0.3, 1.1) * whole
        p = _start(out, "--t-end", "0.03", "--force")
        time.sleep(delay)
        p.send_signal(sig)
        rc = p.wait(timeout=300)
        err = p.stderr.read()
        # 130: SIGTERM became Ctrl-C, the run checkpointed and said so. Seen here: such a
        # run, main() having returned 130, ended by SIGINT (-2) instead. CPython does that
        # when its "unhandled KeyboardInterrupt" flag is set, which happens when the
        # exception passes through code run by the C API's PyRun_* even if Python catches it
        # later. A shell shows 130 for both.
        handled = rc in (130, -signal.SIGINT) and "compare: interrupted" in err
        assert rc in (0, -signal.SIGKILL, -signal.SIGTERM) or handled, (seed, rc, err)
        assert "Traceback" not in err, (seed, err)
        recover(res)  # what the next run does first (a no-op where folders are exchanged)
        got = _files(res)
        if got == old:
            outcomes.append(("old", sig.name, round(delay, 2), rc))
            continue
        meta = _complete(res)
        new_hash = new_hash or meta["case_hash"]
        assert meta["case_hash"] == new_hash != old_hash, (seed, k)
        outcomes.append(("new", sig.name, round(delay, 2), rc))
        old = got  # the next --force replaces this one
    # a SIGTERM while the steps run (the first snapshot, at t = 0, is written in the time
    # loop): the run checkpoints, leaves the result alone, and --resume finishes it
    longer = ["--t-end", "0.1", "--set", "run.snapshot_interval=0.01"]
    partial = res.with_name("sph.partial")
    first = partial / "snapshots" / "particles_00000.vtu"
    shutil.rmtree(partial, ignore_errors=True)  # a killed run's: wait for the new one's
    p = _start(out, *longer, "--force")
    while not first.exists() and p.poll() is None:
        time.sleep(0.01)
    p.send_signal(signal.SIGTERM)
    rc = p.wait(timeout=300)
    err = p.stderr.read()
    assert rc in (130, -signal.SIGINT) and "compare: interrupted" in err, (seed, rc, err)
    assert (partial / "checkpoint.pkl").exists() and _files(res) == old
    p = _start(out, *longer, "--resume")
    assert p.wait(timeout=300) == 0, p.stderr.read()
    meta = _complete(res)
    assert meta["case_hash"] not in (old_hash, new_hash) and not partial.exists()
    assert meta["t_end"] == pytest.approx(0.1)
    print(f"seed {seed}, whole run {whole:.1f} s, outcomes {outcomes}")
