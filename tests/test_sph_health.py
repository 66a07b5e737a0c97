"""sph.health: each blow-up criterion on a synthetic state (a real solver's arrays, edited),
the outflow's energy bookkeeping, and one real run made to blow up through the CLI."""
import dataclasses
import json
import math
import pickle

import numpy as np
import pytest

from compare import cases
from compare.cli import main
from compare.sph_adapter import scene_of
from sph import health as H
from sph import stepper as st
from sph.solver import SimulationError, Solver

OVER = {"sph.dx": 0.02, "run.snapshot_interval": 0.0, "sph.threads": 1}


@pytest.fixture
def solver():
    """The slope20_h5 flume at dx = 2 cm (338 particles), not stepped: a state at step 100."""
    s = Solver(scene_of(cases.get("slope20_h5", OVER)), [], threads=1)
    s.cnt[st.STEPS], s.acc[st.T] = 100, 0.25
    s.acc[st.DTMIN] = 1e-4
    s.acc[st.FSTEPS] = 100 * len(s.x)
    return s


def failure(s, reason=st.DONE):
    try:
        s.health.check(s, reason)
    except H.BlowUp as e:
        assert isinstance(e, SimulationError)
        return e.failure
    return None


def test_healthy_state_passes_and_the_band_follows_the_mach_number(solver):
    mon = solver.health
    assert failure(solver) is None
    # free fall from the reservoir top (x ~ 0, y ~ 0.29) to the flume end (3 m, bed)
    gx, gy = cases.get("slope20_h5").gravity_vector
    u = math.sqrt(2 * (float(np.max(-(gx * solver.x + gy * solver.y))) + gx * 3.0))
    assert mon.u_ref == pytest.approx(u, rel=1e-12)
    assert mon.u_ref == pytest.approx(4.2, abs=0.1)
    lim = H.Limits()
    m20, m150 = mon.u_ref / 20, mon.u_ref / 150
    assert H.density_band(m20, lim) == pytest.approx(20 * m20 ** 2)      # M^2 binds
    assert H.density_band(m150, lim) == pytest.approx(4 * m150)          # water hammer binds
    assert H.density_band(mon.u_ref / 10, lim) == lim.density_cap
    assert H.density_band(1e-4, lim) == lim.density_floor
    assert mon.band == pytest.approx(20 * m20 ** 2)


def test_non_finite_names_the_particle(solver):
    solver.v[17] = np.nan
    f = failure(solver)
    assert (f.criterion, f.particle, f.step, f.t) == ("non-finite", 17, 100, 0.25)
    assert (f.x, f.y) == (solver.x[17], solver.y[17])
    msg = f.message()
    assert msg.startswith("blow-up at step 100, t = 0.25 s: non-finite: ")
    assert f"particle 17 at (x, y) = ({solver.x[17]:.4g}, {solver.y[17]:.4g}) m" in msg
    assert "\n" not in msg


def test_non_finite_acceleration_names_the_most_compressed(solver):
    solver.rho[40] = solver.scene.density * 1.2  # inside the band
    f = failure(solver, st.NOT_FINITE)
    assert (f.criterion, f.particle) == ("non-finite", 40)


def test_density_outside_the_band(solver):
    band, rho0 = solver.health.band, solver.scene.density
    # a lone compressed particle stores elastic energy that no motion paid for: energy off
    solver.health.limits = dataclasses.replace(solver.health.limits, energy_tol=math.inf)
    solver.rho[:] = rho0
    solver.rho[5] = rho0 * (1 + 0.95 * band)
    assert failure(solver) is None
    solver.rho[9] = rho0 * (1 - 1.05 * band)  # expansion counts too
    f = failure(solver)
    assert (f.criterion, f.particle) == ("density", 9)
    assert f"outside +-{band:.4g}" in f.detail


def test_particle_left_inside_the_obstacle_or_behind_a_wall(solver):
    solver.x[3], solver.y[3] = 1.005, 0.02  # inside the 1 cm thick obstacle at x = 1 m
    f = failure(solver)
    assert (f.criterion, f.particle, f.x, f.y) == ("wall", 3, 1.005, 0.02)
    solver.x[3] = 0.5
    solver.y[8] = -1e-3  # below the bed
    assert failure(solver).particle == 8


def test_particles_past_the_outflow_are_not_outside(solver):
    solver.x[:5] = 3.001
    assert failure(solver, st.OUTFLOW_CROSSED) is None


def test_guard_rate(solver):
    n = len(solver.x)

    def advance(steps, clamps):
        solver.cnt[st.STEPS] += steps
        solver.acc[st.FSTEPS] += steps * n
        solver.cnt[st.CLAMPS] += 1000 * clamps  # contacts with a wall never count
        solver.cnt[st.DEEP] += clamps  # crossings deeper than 0.1 h do
        return failure(solver)

    # a handful of guard events, as healthy runs have, over many short chunks: never fails
    for _ in range(50):
        assert advance(2, 1) is None  # 1 in 676 particle-steps per chunk, 5e-3 over 100 steps
    # one particle in 20 pushed back at every step for 100 steps: the wall no longer holds
    for _ in range(49):
        assert advance(2, 0) is None  # the window forgets the earlier events
    f = None
    for _ in range(50):
        f = f or advance(2, 2 * n // 20)
    assert f is not None and f.criterion == "guard"
    assert f.particle is not None and "particle nearest a solid" in f.detail


def test_guard_rate_function_windows():
    from collections import deque
    hist = deque([(0, 0.0, 0)])
    rate, ev, span = H.guard_rate(hist, 100, 1e4, 5, 100)
    assert (rate, ev, span) == (5e-4, 5, 100)
    rate, ev, span = H.guard_rate(hist, 150, 1.5e4, 105, 100)  # window: steps 0..150
    assert (ev, span) == (105, 150)
    # the window starts at the last check at least 100 steps back: step 100
    rate, ev, span = H.guard_rate(hist, 240, 2.4e4, 105, 100)
    assert (ev, span) == (100, 140) and rate == pytest.approx(100 / 1.4e4)
    rate, ev, span = H.guard_rate(hist, 250, 2.5e4, 105, 100)  # now from step 150
    assert (ev, span) == (0, 100)


def test_time_step_collapse(solver):
    assert failure(solver) is None          # the first check records dt0 = 1e-4
    solver.acc[st.DTMIN] = 0.06e-4
    assert failure(solver) is None
    solver.u[11] = 9.0                       # the fastest particle
    solver.acc[st.DTMIN] = 0.04e-4
    f = failure(solver)
    assert (f.criterion, f.particle) == ("time step", 11)
    assert "< 0.05 x the first (0.0001 s)" in f.detail


def test_energy_growth_without_a_source(solver):
    mon = solver.health
    assert failure(solver) is None
    scale = mon.energy_scale
    m = solver.m.sum()
    # a uniform speed whose kinetic energy is 4.5 % / 5.5 % of M U^2 / 2
    solver.u[:] = math.sqrt(2 * 0.045 * scale / m)
    assert failure(solver) is None
    solver.u[:] = math.sqrt(2 * 0.055 * scale / m)
    solver.u[21] *= 1.01
    assert failure(solver) is None  # above 5 %, but not yet for energy_hold (0.05 s)
    solver.acc[st.T] += 0.06
    f = failure(solver)
    assert (f.criterion, f.particle) == ("energy", 21)


def test_energy_burst_that_relaxes_passes_and_a_jump_fails_at_once(solver):
    scale, m = solver.health.energy_scale, solver.m.sum()
    solver.u[:] = math.sqrt(2 * 0.08 * scale / m)  # 8 %: a burst ...
    assert failure(solver) is None
    solver.acc[st.T] += 0.03
    solver.u[:] = math.sqrt(2 * 0.02 * scale / m)  # ... gone within 0.03 s
    assert failure(solver) is None
    solver.acc[st.T] += 0.06
    assert failure(solver) is None
    solver.u[:] = math.sqrt(2 * 0.25 * scale / m)  # 25 % > energy_hard: at once
    f = failure(solver)
    assert f is not None and f.criterion == "energy"


def test_energy_falls_freely_and_rises_only_from_its_minimum(solver):
    mon = solver.health
    e0 = mon.energy_min
    solver.x[:] += 0.5                       # every particle 50 cm downslope: E falls
    assert failure(solver) is None and mon.energy_min < e0
    e1 = mon.energy_min
    # M gx 0.5 m over M U^2 / 2: 11 % of the scale
    assert (e0 - e1) / mon.energy_scale == pytest.approx(0.113, abs=0.003)
    solver.x[:] -= 0.2                       # 20 cm back up: a rise of 4.5 % < 5 %
    assert failure(solver) is None
    solver.x[:] -= 0.05                      # 25 cm back: 5.6 % > 5 % ...
    assert failure(solver) is None
    solver.acc[st.T] += 0.06                 # ... held for 0.06 s
    f = failure(solver)
    assert f is not None and f.criterion == "energy"


def test_the_outflow_carries_its_energy_out(solver):
    """120 particles leave at x = 3 m: without booking their (negative: low potential) energy,
    removing them would raise the total by 24 % of the scale, an energy failure."""
    mon = solver.health
    idx = np.arange(120)
    solver.x[idx], solver.y[idx] = 2.999, 0.05 + 0.001 * idx
    assert failure(solver) is None
    solver.x[idx] = 3.0005
    assert failure(solver, st.OUTFLOW_CROSSED) is None
    gone = solver.x > 3.0
    booked = mon.energy_out
    solver._remove(gone)
    assert failure(solver) is None
    gx, gy = solver.scene.body_force
    lost = -(gx * 3.0005 + gy * (0.05 + 0.001 * idx)).sum() * solver.scene.mass[0]
    assert booked == pytest.approx(lost, rel=1e-3)  # elastic energy at rho0: none
    assert -booked / mon.energy_scale > 0.2


def test_blow_up_pickles_with_its_failure():
    f = H.Failure(3, 0.5, "density", "x", 4, 1.0, 0.1)
    e = pickle.loads(pickle.dumps(H.BlowUp(f)))
    assert isinstance(e, SimulationError) and e.failure == f and str(e) == f.message()


@pytest.mark.slow
def test_real_run_blows_up_with_one_line_and_its_files(tmp_path, capsys):
    """cfl = 4 with the implicit viscous scheme (the explicit viscous limit would bind) and the
    paper's density (no delta-SPH, which keeps even this run stable to 0.2 s): time
    steps up to 16 times the stable acoustic one (the force limit binds too); the energy grows
    (0.18 M U^2/2 by 0.08 s when let run): the run must stop within 0.2 s."""
    out = tmp_path / "runs"
    code = main(["run", "--case", "slope20_h5", "--code", "sph", "--dx", "0.02", "--t-end",
                 "0.2", "--set", "sph.cfl=4", "--set", "sph.viscous_scheme=implicit", "--set",
                 "sph.density_diffusion=0", "--set", "sph.threads=1", "--set",
                 "run.snapshot_interval=0", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 3
    lines = err.strip().splitlines()
    assert lines[0].startswith("compare: run failed: sph: blow-up at step ")
    assert "particle " in lines[0] and " s: " in lines[0]
    work = out / "slope20_h5" / "sph.partial"
    assert lines[1] == (f"checkpoint.pkl, blowup.vtu (the last state) and failure.json in "
                        f"{work}")
    doc = json.loads((work / "failure.json").read_text())
    assert doc["criterion"] in ("non-finite", "density", "wall", "guard", "time step", "energy")
    assert 0 < doc["t"] < 0.2 and doc["message"] in lines[0]
    assert (work / "checkpoint.pkl").stat().st_size > 0
    import meshio
    mesh = meshio.read(work / "blowup.vtu")
    assert len(mesh.points) > 0 and "density" in mesh.point_data
    assert not (out / "slope20_h5" / "sph" / "run.json").exists()
