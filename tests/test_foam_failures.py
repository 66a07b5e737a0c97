"""OpenFOAM failures without OpenFOAM: the log monitor on synthetic interFoam output, a fake
``interFoam`` that stops early or blows up, and the command line's report (exit 3).

A real failing interFoam run (FOAM FATAL from a missing scheme) is in tests/test_foam_run.py.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from compare import foam_adapter
from compare.cli import EXIT_RUN_FAILED, main
from foam_cases import FlumeParams, write_case
from foam_cases import runner as R
from foam_cases.runner import FoamError, _Monitor
from foam_util import needs_foam


def _step(t: float, co: float = 0.4, cont: tuple[float, ...] = (1e-5, 1e-6, 1e-7),
          dt: float = 1e-3) -> str:
    """One time step of interFoam's log (Courant, deltaT, Time, the correctors)."""
    lines = [f"Courant Number mean: 0.05 max: {co}",
             "Interface Courant Number mean: 0.003 max: 0.39", f"deltaT = {dt}", f"Time = {t}",
             "", "PIMPLE: iteration 1",
             "smoothSolver:  Solving for alpha.mud, Initial residual = 0.0007, "
             "Final residual = 1e-09, No Iterations 3"]
    for c in cont:
        lines += ["GAMG:  Solving for p_rgh, Initial residual = 0.0003, Final residual = 6e-06, "
                  "No Iterations 2",
                  f"time step continuity errors : sum local = {c}, global = -1.6e-07, "
                  "cumulative = 7.8e-05"]
    lines += ["ExecutionTime = 277.56 s  ClockTime = 812 s", ""]
    return "\n".join(lines) + "\n"


def test_a_healthy_log_is_not_a_failure():
    m = _Monitor(max_co=0.5)
    m.feed("trapFpe: Floating point exception trapping enabled (FOAM_SIGFPE).\n"
           "fileModificationChecking : Monitoring run-time modified files using timeStampMaster"
           "\nDICPCG:  Solving for pcorr, Initial residual = 0, Final residual = 0, No "
           "Iterations 0\ntime step continuity errors : sum local = 0, global = 0, "
           "cumulative = 0\nCourant Number mean: 0 max: 0\n\nStarting time loop\n\n")
    for k in range(1, 50):
        m.feed(_step(k * 1e-3, co=0.5, cont=(2e-4, 1e-5, 2.4e-6)))  # the worst seen in runs
    m.finish()
    assert not m.failure and m.steps == 49 and m.t == pytest.approx(0.049)
    assert m.continuity[-1] == 2.4e-6  # the final corrector's error is the one judged


def test_fatal_error_names_its_cause_and_time():
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.01) + _step(0.011))
    m.feed("\n\n--> FOAM FATAL IO ERROR: \nkeyword div(rhoPhi,U) is undefined in dictionary "
           '"system/fvSchemes.divSchemes"\n\nfile: system/fvSchemes.divSchemes\n')
    assert m.failure.startswith("FOAM FATAL IO ERROR: keyword div(rhoPhi,U) is undefined")
    assert m.failure_t == pytest.approx(0.011)


def test_courant_blow_up_nan_and_floating_point_exception():
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.2) + _step(0.201, co=12.5))
    assert m.failure == "Courant number blew up (max Co = 12.5 > 10)"
    assert m.failure_t == pytest.approx(0.2)  # reported before the step's Time line
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.3) + "DILUPBiCGStab:  Solving for Ux, Initial residual = nan, "
           "Final residual = nan, No Iterations 1000\n")
    assert m.failure.startswith("NaN in the solution") and m.failure_t == pytest.approx(0.3)
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.4) + "#0  Foam::error::printStack(Foam::Ostream&) at ??\n"
           "#1  Foam::sigFpe::sigHandler(int) at ??\n")
    assert m.failure.startswith("floating point exception")
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.5, dt=1e-10))
    assert m.failure.startswith("time step collapsed")


def test_growing_continuity_errors_stop_the_run_a_single_spike_does_not():
    m = _Monitor(max_co=0.5)
    for k, e in enumerate([2e-6, 5e-3, 3e-6, 2e-6], 1):  # one spike: not growing
        m.feed(_step(k * 1e-3, cont=(1e-4, e)))
    m.finish()
    assert not m.failure
    m = _Monitor(max_co=0.5)
    for k, e in enumerate([2e-6, 3e-6, 2e-6, 8e-4, 2e-3, 6e-3, 2e-2], 1):
        m.feed(_step(k * 1e-3, cont=(1e-3, e)))
    assert m.failure.startswith("continuity errors growing (sum local = 0.002")
    assert m.failure_t == pytest.approx(0.005)  # the step whose error crossed, not the next
    m = _Monitor(max_co=0.5)
    m.feed(_step(0.001, cont=(0.5, 0.2)))
    m.finish()  # the last step of a log counts too
    assert m.failure.startswith("continuity errors growing (sum local = 0.2")


def _fake_foam(tmp_path: Path, monkeypatch, script: str) -> None:
    """OpenFOAM's environment with ``interFoam`` replaced by a shell script."""
    bin_dir = tmp_path / "fakebin"
    bin_dir.mkdir()
    exe = bin_dir / "interFoam"
    exe.write_text("#!/bin/sh\n" + script)
    exe.chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    monkeypatch.setattr(R, "foam_env", lambda: env)


def test_a_solver_that_stops_early_without_an_error_is_a_failure(tmp_path, monkeypatch):
    _fake_foam(tmp_path, monkeypatch, "printf 'Time = 0.1\\nTime = 0.2\\nEnd\\n'\nexit 0\n")
    with pytest.raises(FoamError) as e:
        R.run_solver(tmp_path, 1, t_end=1.0, max_co=0.5, t_start=0.0, progress=False,
                     poll=0.01)
    assert e.value.reason == ("interFoam stopped at t = 0.2 s, before endTime = 1 s, "
                              "without an error")
    assert "End" in e.value.tail and "log.interFoam" in str(e.value)


def test_a_blowing_up_solver_is_stopped(tmp_path, monkeypatch):
    # prints a Courant blow-up, then would run for a minute: the runner must kill it
    _fake_foam(tmp_path, monkeypatch, "printf 'Time = 0.05\\nCourant Number mean: 1 max: 99\\n'"
               "\nsleep 60\n")
    with pytest.raises(FoamError) as e:
        R.run_solver(tmp_path, 1, t_end=1.0, max_co=0.5, t_start=0.0, progress=False,
                     poll=0.01)
    assert e.value.reason.startswith("interFoam failed at t = 0.05 s: Courant number blew up")


def test_a_solver_that_writes_nothing_is_a_failure(tmp_path, monkeypatch):
    case_dir = tmp_path / "case"
    write_case(FlumeParams(dx=0.025, t_end=0.2, write_interval=0.1), case_dir)
    (case_dir / "constant" / "polyMesh").mkdir(parents=True)
    (case_dir / "0").mkdir()  # as if meshed and set up: a resumed start from t = 0
    _fake_foam(tmp_path, monkeypatch, "printf 'Time = 0.1\\nTime = 0.2\\nEnd\\n'\n")
    with pytest.raises(FoamError) as e:
        R.run(case_dir, progress=False, resume=True)
    assert e.value.reason == ("interFoam wrote no results at endTime = 0.2 s "
                              "(latest written time: 0.0)")


def test_the_command_line_reports_a_foam_failure_with_exit_3(tmp_path, monkeypatch, capsys):
    log = tmp_path / "log.interFoam"
    log.write_text("".join(_step(k * 1e-3) for k in range(1, 30)) + "--> FOAM FATAL ERROR:\n")

    def failing_run(case_dir, progress=True, resume=False):
        raise FoamError("interFoam failed at t = 0.029 s: FOAM FATAL ERROR", log)

    monkeypatch.setattr(foam_adapter, "check_available", lambda: "v1912")
    monkeypatch.setattr(foam_adapter, "run", failing_run)
    out = tmp_path / "runs"
    rc = main(["run", "--case", "slope20_h5", "--code", "foam", "--dx", "0.025", "--t-end",
               "0.1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.splitlines()
    assert rc == EXIT_RUN_FAILED == 3
    assert err[0] == ("compare: run failed: foam run of slope20_h5: interFoam failed at "
                      "t = 0.029 s: FOAM FATAL ERROR")
    assert err[1] == f"last lines of {log}:" and err[-2] == "  | --> FOAM FATAL ERROR:"
    assert "foam.partial" in err[-1] and "--resume" in err[-1]
    assert len(err) == 2 + R.TAIL + 1
    # the failed run stays aside for inspection; no result folder was made
    assert not (out / "slope20_h5" / "foam").exists()
    assert (out / "slope20_h5" / "foam.partial" / "case" / "foam_case.json").is_file()


def test_the_solver_dies_with_a_killed_runner(tmp_path):
    """A runner killed by SIGKILL (no cleanup runs) takes its solver with it."""
    import signal
    import subprocess
    import sys
    import time
    bin_dir = tmp_path / "fakebin"
    bin_dir.mkdir()
    exe = bin_dir / "interFoam"
    exe.write_text(f"#!/bin/sh\necho $$ > {tmp_path / 'pid'}\nexec sleep 60\n")
    exe.chmod(0o755)
    code = ("import os, sys\nfrom pathlib import Path\nfrom foam_cases import runner as R\n"
            "env = {**os.environ, 'PATH': sys.argv[2] + ':' + os.environ['PATH']}\n"
            "R.foam_env = lambda: env\n"
            "R.run_solver(Path(sys.argv[1]), 1, 1.0, 0.5, 0.0, progress=False)\n")
    root = Path(__file__).resolve().parent.parent
    runner = subprocess.Popen([sys.executable, "-c", code, str(tmp_path), str(bin_dir)],
                              cwd=root, env={**os.environ, "PYTHONPATH": str(root)})
    pid_file = tmp_path / "pid"
    deadline = time.monotonic() + 60
    while not pid_file.exists() or not pid_file.read_text().strip():
        assert time.monotonic() < deadline and runner.poll() is None
        time.sleep(0.05)
    solver = int(pid_file.read_text())
    runner.send_signal(signal.SIGKILL)
    runner.wait()
    for _ in range(100):  # the kernel sends SIGTERM to the orphan at once
        try:
            state = Path(f"/proc/{solver}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except FileNotFoundError:
            break
        if state == "Z":  # dead, not yet reaped by whoever adopted it
            break
        time.sleep(0.05)
    else:
        os.kill(solver, signal.SIGKILL)
        pytest.fail("the solver outlived its killed runner")


@pytest.mark.foam
@needs_foam
def test_a_real_fatal_error_through_the_command_line(tmp_path, monkeypatch, capsys):
    """interFoam itself fails (a scheme removed from the written case): exit 3, one line
    naming FOAM FATAL and the time, the log's last lines, no result folder."""
    from foamlib import FoamFile

    def broken_case(p, dest):
        meta = write_case(p, dest)
        del FoamFile(Path(dest) / "system" / "fvSchemes")["divSchemes"]["div(rhoPhi,U)"]
        return meta

    monkeypatch.setattr(foam_adapter, "write_case", broken_case)
    out = tmp_path / "runs"
    rc = main(["run", "--case", "slope20_h5", "--code", "foam", "--dx", "0.025", "--t-end",
               "0.05", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.splitlines()
    assert rc == 3, err
    m = re.match(r"compare: run failed: foam run of slope20_h5: interFoam failed at "
                 r"t = (\S+) s: FOAM FATAL IO ERROR: .*div\(rhoPhi,U\)", err[0])
    assert m and 0 < float(m.group(1)) < 0.005, err[0]  # in the first time step
    assert err[1].startswith("last lines of ") and err[1].endswith("log.interFoam:")
    assert not (out / "slope20_h5" / "foam").exists()
