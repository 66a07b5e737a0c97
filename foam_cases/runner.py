"""Run a generated case: mesh, reservoir, decomposition, the solver (interFoam or interIsoFoam,
serial or MPI), with logs, a progress line, failure detection and resume.

Each OpenFOAM application writes ``log.<application>`` in the case folder. The solver is
started with :mod:`subprocess` rather than through foamlib because the runner must read its
log while it runs (progress, Courant blow-up, NaN) and stop it when it goes wrong.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from functools import lru_cache
from pathlib import Path
from typing import IO, Any

from foamlib import FoamFile

from .generate import read_meta
from .params import FlumeParams

BASHRC = "/usr/share/openfoam/etc/bashrc"
TAIL = 25  # log lines quoted in an error


class FoamError(RuntimeError):
    """An OpenFOAM step failed; the message ends with the last lines of its log.

    ``reason`` is the one-line cause (criterion and simulated time), ``log`` the log file
    and ``tail`` its last lines (empty when there is no log).
    """

    def __init__(self, reason: str, log: Path | None = None):
        self.reason, self.log = reason, log
        self.tail = _tail(log) if log is not None else ""
        super().__init__(reason if log is None else
                         f"{reason}; last lines of {log}:\n{self.tail}")


class FoamNotFound(FoamError):
    """OpenFOAM (interFoam) is not installed or its environment cannot be set up."""


@lru_cache(maxsize=1)
def foam_env() -> dict[str, str]:
    """The environment OpenFOAM's applications need (Debian's bashrc sourced once).

    Raises
    ------
    FoamNotFound
        When interFoam cannot be found even after sourcing the bashrc.
    """
    env = dict(os.environ)
    if not (env.get("WM_PROJECT_DIR") and shutil.which("interFoam", path=env.get("PATH"))):
        bashrc = env.get("FOAM_BASHRC", BASHRC)
        if not Path(bashrc).is_file():
            raise FoamNotFound(f"no OpenFOAM environment: {bashrc} does not exist")
        # The bashrc prints harmless complaints about helper scripts Debian does not ship.
        out = subprocess.run(["bash", "-c", f'. "{bashrc}" >/dev/null 2>&1; env -0'],
                             capture_output=True, check=False, env=env).stdout
        env = dict(item.split("=", 1) for item in out.decode().split("\0") if "=" in item)
    if not shutil.which("interFoam", path=env.get("PATH")):
        raise FoamNotFound("interFoam is not on the PATH of the OpenFOAM environment")
    # Open MPI refuses to run as root unless told; containers often are root. The vader
    # single-copy mechanism fails in many containers (no ptrace): plain copies always work.
    # Ranks yield the core while they wait for each other: on a machine shared with other
    # work, busy-polling ranks slow everything down (measured: a 2-rank test 8x slower).
    env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_btl_vader_single_copy_mechanism="none",
               OMPI_MCA_mpi_yield_when_idle="1")
    return env


def openfoam_version() -> str:
    """The OpenFOAM version string (e.g. ``v1912``); raises :class:`FoamNotFound`."""
    return foam_env().get("WM_PROJECT_VERSION", "unknown")


def _tail(path: Path, n: int = TAIL) -> str:
    try:
        lines = path.read_text(errors="replace").splitlines()
    except OSError:
        return "(no log)"
    return "\n".join(lines[-n:])


def app_log(case_dir: Path, app: str) -> Path:
    """The log of OpenFOAM application ``app`` in the case (``log.<app>``)."""
    return case_dir / f"log.{app}"


def run_tool(case_dir: Path, app: str, *args: str) -> None:
    """Run one OpenFOAM utility in the case, its output in ``log.<app>``; raise on failure."""
    log = app_log(case_dir, app)
    with open(log, "w") as f:
        rc = subprocess.run([app, *args], cwd=case_dir, env=foam_env(), stdout=f,
                            stderr=subprocess.STDOUT, check=False).returncode
    text = log.read_text(errors="replace")
    if rc != 0 or "FOAM FATAL" in text:
        raise FoamError(f"{app} failed (exit {rc})", log)


def time_dirs(case_dir: Path, ranks: int) -> list[float]:
    """Written times (the processor0 ones for decomposed runs), sorted."""
    base = case_dir / "processor0" if ranks > 1 else case_dir
    out = []
    for d in base.glob("*"):
        try:
            t = float(d.name)
        except ValueError:
            continue
        if d.is_dir():
            out.append(t)
    return sorted(out)


def prepare(case_dir: Path, ranks: int) -> None:
    """Mesh, initial fields (reservoir), cell centres and, for MPI, the decomposition."""
    for old in ["0", "constant/polyMesh", "postProcessing", *map(str, case_dir.glob("processor*"))]:
        shutil.rmtree(case_dir / old, ignore_errors=True)
    for d in case_dir.iterdir():  # results of an earlier run
        try:
            float(d.name)
        except ValueError:
            continue
        shutil.rmtree(d)
    shutil.copytree(case_dir / "0.orig", case_dir / "0")
    run_tool(case_dir, "blockMesh")
    run_tool(case_dir, "setFields")
    # Cell centres for the final alpha field and the viscosity check (0/C).
    run_tool(case_dir, "postProcess", "-func", "writeCellCentres", "-time", "0")
    _check_outflow_order(case_dir)
    if ranks > 1:
        run_tool(case_dir, "decomposePar", "-force")


def _check_outflow_order(case_dir: Path) -> None:
    """The generator wrote the outflow's air pressure assuming blockMesh's face order; the
    face centres of the real mesh must agree (else the pressure list would be scrambled)."""
    import numpy as np
    from foamlib import FoamFieldFile

    meta = read_meta(case_dir)["params"]
    if not meta["outflow"]:
        return  # a closed flume: no outflow patch
    bf = FoamFieldFile(case_dir / "0" / "p_rgh").boundary_field
    cf = np.asarray(FoamFieldFile(case_dir / "0" / "C").boundary_field["outflow"]["value"])
    expected = meta["rho_air"] * (meta["gravity"][0] * cf[:, 0] + meta["gravity"][1] * cf[:, 1])
    got = np.asarray(bf["outflow"]["p"], dtype=float)
    if got.shape != expected.shape or np.abs(got - expected).max() > 1e-6:
        raise FoamError("the outflow air pressure does not match the mesh's face order "
                        "(0/p_rgh against 0/C)")


class _Monitor:
    """Follows the solver log: time, step count, Courant number, and the failure criteria.

    A run fails (``failure`` names the criterion, ``failure_t`` the simulated time) on:

    - ``FOAM FATAL`` (the first line of OpenFOAM's explanation is quoted);
    - NaN in any line, or a floating point exception (OpenFOAM's sigFpe trap);
    - a Courant number above ``max(20 maxCo, 5)``: the solver is far off its time-step control;
    - a time step below 1e-9 s;
    - continuity errors growing: the ``sum local`` continuity error of a time step's final
      pressure corrector above ``CONTINUITY_LIMIT`` and rising over the last
      ``CONTINUITY_STEPS`` steps, or above ``CONTINUITY_HARD`` once. Healthy flume runs
      (5-10 mm, 0-10 s) peak at 2.4e-6 after the final corrector (2e-4 after the first).
    """

    TIME = re.compile(r"^Time = (\S+)")
    CO = re.compile(r"^Courant Number mean: \S+ max: (\S+)")
    DT = re.compile(r"^deltaT = (\S+)")
    CONT = re.compile(r"^time step continuity errors : sum local = ([^,\s]+)")
    CONTINUITY_LIMIT = 1e-3
    CONTINUITY_STEPS = 3
    CONTINUITY_HARD = 1e-1

    def __init__(self, max_co: float):
        self.t = self.dt = self.co = 0.0
        self.steps = 0
        self.failure = ""
        self.failure_t: float | None = None
        self.blowup_co = max(20 * max_co, 5.0)
        self.continuity: list[float] = []  # final-corrector error of each finished step
        self._cont_step: float | None = None
        self._fatal_detail = False
        self._rest = ""

    def feed(self, text: str) -> None:
        lines = (self._rest + text).split("\n")
        self._rest = lines.pop()
        for line in lines:
            self._line(line.strip())

    def _fail(self, reason: str) -> None:
        if not self.failure:
            self.failure, self.failure_t = reason, self.t

    def _line(self, line: str) -> None:
        if self._fatal_detail and line:
            self._fatal_detail = False
            self.failure = f"{self.failure}: {line[:160]}"
        if "FOAM FATAL" in line:
            if not self.failure:
                self._fail(line.lstrip("-> ").rstrip(": ") or "FOAM FATAL ERROR")
                self._fatal_detail = True
        elif "sigFpe::sigHandler" in line:  # the stack trace of OpenFOAM's FPE trap (the
            # header's "trapFpe: Floating point exception trapping enabled" is not one)
            self._fail(f"floating point exception ({line[:80]})")
        elif re.search(r"\bnan\b", line, re.IGNORECASE):
            self._fail(f"NaN in the solution ({line[:80]})")
        elif m := self.TIME.match(line):
            self._end_step()
            self.t = float(m.group(1))
            self.steps += 1
        elif m := self.CO.match(line):
            self.co = float(m.group(1))
            if self.co > self.blowup_co:
                self._fail(f"Courant number blew up (max Co = {self.co:.3g} > "
                           f"{self.blowup_co:g})")
        elif m := self.DT.match(line):
            self.dt = float(m.group(1))
            if self.dt < 1e-9:
                self._fail(f"time step collapsed (deltaT = {self.dt:.3g} s)")
        elif m := self.CONT.match(line):
            self._cont_step = float(m.group(1))

    def _end_step(self) -> None:
        """A time step ended: judge the continuity error of its final corrector."""
        if self._cont_step is None:
            return
        e, self._cont_step = self._cont_step, None
        self.continuity.append(e)
        last = self.continuity[-self.CONTINUITY_STEPS:]
        rising = (len(last) == self.CONTINUITY_STEPS
                  and all(b > a for a, b in zip(last, last[1:])))
        if e > self.CONTINUITY_HARD or (e > self.CONTINUITY_LIMIT and rising):
            self._fail(f"continuity errors growing (sum local = {e:.3g} after the final "
                       f"corrector; limit {self.CONTINUITY_LIMIT:g} rising over "
                       f"{self.CONTINUITY_STEPS} steps, or {self.CONTINUITY_HARD:g})")

    def finish(self) -> None:
        """The log ended: its last line and its last step count too."""
        self.feed("\n")
        self._end_step()


def _die_with_parent() -> None:
    """In the solver's child process: get SIGTERM when the runner dies, even by SIGKILL.

    The solver runs in its own session (so that it can be stopped as a group); without this
    it would outlive a killed runner and go on writing into a folder the next run reuses.
    mpirun passes the SIGTERM on to its ranks. Linux only (prctl); elsewhere a no-op.
    """
    try:
        import ctypes
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):
        pass


def _raise_on_sigterm() -> Any:
    """Turn SIGTERM into KeyboardInterrupt (main thread only), so the solver is stopped too."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt("terminated")

    return signal.signal(signal.SIGTERM, handler)


def _fmt_eta(s: float) -> str:
    return f"{int(s // 60)}:{int(s % 60):02d}" if s == s and s < 1e7 else "?"


def solver_of(params: dict[str, Any]) -> str:
    """The solver that a case's parameters name (cases written before there was a choice
    take ``FlumeParams``' default, interFoam)."""
    return str(params.get("solver", FlumeParams.solver))


def run_solver(case_dir: Path, ranks: int, t_end: float, max_co: float, t_start: float,
               progress: bool = True, stream: IO[str] = sys.stderr, poll: float = 0.5,
               solver: str = "interFoam") -> dict[str, Any]:
    """Run ``solver`` (``mpirun -np N <solver> -parallel`` for N > 1) until endTime.

    Returns ``steps``, ``solver_wall_time_s``, ``t_reached``; raises :class:`FoamError` on a
    failure, quoting the end of the log.
    """
    cmd = [solver] if ranks == 1 else [
        "mpirun", "--oversubscribe", "-np", str(ranks), solver, "-parallel"]
    log = app_log(case_dir, solver)
    mon = _Monitor(max_co)
    t0 = time.monotonic()
    last_print = 0.0
    with open(log, "a") as out, open(log, "r", errors="replace") as follow:
        follow.seek(0, os.SEEK_END)
        out.write(f"\n# mudflow-compare: {' '.join(cmd)} from t = {t_start}\n")
        out.flush()
        proc = subprocess.Popen(cmd, cwd=case_dir, env=foam_env(), stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True,
                                preexec_fn=_die_with_parent)
        old_term = _raise_on_sigterm()
        try:
            while True:
                done = proc.poll() is not None
                mon.feed(follow.read())
                if mon.failure and not done:
                    os.killpg(proc.pid, signal.SIGTERM)
                    proc.wait()
                    done = True
                now = time.monotonic()
                if progress and (now - last_print > 1.0 or done):
                    last_print = now
                    frac = (mon.t - t_start) / max(t_end - t_start, 1e-12)
                    eta = (now - t0) * (1 - frac) / frac if frac > 0 else float("nan")
                    stream.write(f"\r{solver} t = {mon.t:.4f} / {t_end:g} s  "
                                 f"dt {mon.dt:.2e}  Co {mon.co:.2f}  "
                                 f"ETA {_fmt_eta(eta)}   ")
                    stream.flush()
                if done:
                    break
                time.sleep(poll)
        except BaseException:  # Ctrl-C or any error here: do not leave the solver running
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
                proc.wait()
            raise
        finally:
            if old_term is not None:
                signal.signal(signal.SIGTERM, old_term)
            if progress:
                stream.write("\n")
    mon.finish()  # the last line may lack its newline (a final FATAL line counts too)
    if mon.failure or proc.returncode != 0:
        t = mon.failure_t if mon.failure_t is not None else mon.t
        reason = mon.failure or f"the solver exited with status {proc.returncode}"
        raise FoamError(f"{solver} failed at t = {t:g} s: {reason}", log)
    if mon.t < t_end - max(2 * mon.dt, 1e-9 * t_end):
        raise FoamError(f"{solver} stopped at t = {mon.t:g} s, before endTime = {t_end:g} s, "
                        "without an error", log)
    return {"steps": mon.steps, "solver_wall_time_s": time.monotonic() - t0,
            "t_reached": mon.t}


def run(case_dir: str | Path, progress: bool = True, resume: bool = False,
        stream: IO[str] = sys.stderr) -> dict[str, Any]:
    """Prepare (unless resuming) and run a case written by :func:`foam_cases.write_case`.

    Parameters
    ----------
    case_dir : path
        The case folder.
    progress : bool
        Show a progress line (simulated time, ETA) on ``stream``.
    resume : bool
        Continue from the latest written time instead of starting over (a case that has no
        mesh yet starts over).

    Returns
    -------
    dict
        ``steps`` (this invocation), ``wall_time_s``, ``ranks``, ``start_time``, ``end_time``,
        ``resumed`` and the OpenFOAM ``version``.
    """
    case_dir = Path(case_dir)
    p = read_meta(case_dir)["params"]
    ranks, t_end = int(p["ranks"]), float(p["t_end"])
    version = openfoam_version()
    t0 = time.monotonic()
    times = time_dirs(case_dir, ranks) if resume else []
    resumed = resume and (case_dir / "constant" / "polyMesh").is_dir() and bool(times)
    if not resumed:
        prepare(case_dir, ranks)
        times = [0.0]
    start = max(times)
    cd = FoamFile(case_dir / "system" / "controlDict")
    cd["startFrom"] = "latestTime" if resumed else "startTime"
    steps = 0
    if start < t_end * (1 - 1e-9):
        info = run_solver(case_dir, ranks, t_end, float(p["max_co"]), start, progress, stream,
                          solver=solver_of(p))
        steps = info["steps"]
    written = time_dirs(case_dir, ranks)
    if not written or max(written) < t_end * (1 - 1e-6):
        raise FoamError(f"{solver_of(p)} wrote no results at endTime = {t_end:g} s (latest "
                        f"written time: {max(written) if written else 'none'})",
                        app_log(case_dir, solver_of(p)))
    if ranks > 1:
        run_tool(case_dir, "reconstructPar", "-latestTime")
    return {"steps": steps, "wall_time_s": time.monotonic() - t0, "ranks": ranks,
            "start_time": start, "end_time": t_end, "resumed": resumed,
            "version": version}
