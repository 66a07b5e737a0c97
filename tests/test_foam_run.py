"""Real interFoam runs, coarse and short: `compare run --code foam` end to end, MPI, resume,
failures, mass, and the Herschel-Bulkley viscosity of OpenFOAM against its definition.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from foamlib import FoamFile

from compare import cases
from compare.case import CaseError
from compare.cli import main
from compare.foam_adapter import check_available, run_case
from compare.series import read_csv, read_json
from foam_cases import read_meta, write_case
from foam_cases.mesh import Grid
from foam_cases.reader import read_field, read_volume
from foam_cases.runner import FoamError, _Monitor, foam_env, run
from foam_util import needs_foam

pytestmark = [pytest.mark.foam, needs_foam]

DX, T_END = 0.02, 0.5  # 3018 cells; the front reaches the obstacle at about 0.39 s
SENSOR_Q = ("depth", "discharge", "velocity", "momentum", "integrated_momentum",
            "kinetic_energy")
EXPECTED = ({("front", "bed"), ("depth", "upstream"), ("first_contact", "obstacle")}
            | {(q, s) for q in SENSOR_Q for s in ("X1", "X2", "X3", "Xobs")}
            | {(q, "obstacle") for q in ("pressure_max", "pressure_mean", "force", "impulse")})


def _cli_run(out: Path, *extra: str) -> Path:
    rc = main(["run", "--case", "slope20_h5", "--code", "foam", "--dx", str(DX), "--t-end",
               str(T_END), "--out", str(out), "--quiet", *extra])
    assert rc == 0
    return out / "slope20_h5" / "foam"


@pytest.fixture(scope="module")
def serial(tmp_path_factory) -> Path:
    return _cli_run(tmp_path_factory.mktemp("serial"))


@pytest.fixture(scope="module")
def parallel(tmp_path_factory) -> Path:
    return _cli_run(tmp_path_factory.mktemp("mpi"), "--np", "2")


def test_series_and_run_json(serial):
    s = read_csv(serial / "series.csv")
    assert set(s.keys()) == EXPECTED
    meta = read_json(serial / "run.json")
    case = cases.get("slope20_h5")
    assert meta["code"] == "foam" and meta["case"] == "slope20_h5"
    assert meta["case_hash"] == case.with_overrides({"run.t_end": T_END}).hash()
    assert meta["dx"] == DX and meta["ranks"] == 1 and meta["steps"] > 50
    assert meta["cells"] == 151 * 20 - 2  # 3 m x 0.4 m at 20 mm minus the obstacle's 2 cells
    assert meta["wall_time_s"] > 0 and meta["openfoam_version"].startswith("v")
    assert meta["foamlib_version"] == "1.7.10"
    assert meta["parameters"]["tau0"] == pytest.approx(35.0 / 2000.0)
    assert set(meta["mapping"]) >= {"k", "tau0", "nu0", "n"}


def test_observables_are_consistent(serial):
    s = read_csv(serial / "series.csv")
    t, front = s.get("front", "bed")
    assert abs(front[0] - 0.45) <= DX  # the reservoir edge, within a cell
    assert np.all(np.diff(front) > -0.5 * DX)  # the surge does not retreat
    (tc,), _ = s.get("first_contact", "obstacle")
    assert 0.3 < tc < T_END
    assert np.interp(tc, t, front) == pytest.approx(1.0, abs=2 * DX)  # front at the face
    tp, pmax = s.get("pressure_max", "obstacle")
    far = np.interp(tp, t, front) < 0.988 - 0.1  # the surge still 10 cm from the window
    assert far.sum() > 10 and np.all(np.abs(pmax[far]) < 50.0)  # air: a few Pa
    # Mud piled against the face: gauge p exceeds the hydrostatics of the obstacle height
    # (p_rgh = p - rho g.x would be about -3 kPa here).
    assert pmax[-1] > 2000.0 * 9.81 * 0.05
    _, pmean = s.get("pressure_mean", "obstacle")
    assert 0 < pmean[-1] <= pmax[-1]
    tf, force = s.get("force", "obstacle")
    ti, impulse = s.get("impulse", "obstacle")
    assert impulse[-1] == pytest.approx(np.trapezoid(force, tf), rel=1e-6)
    td, depth = s.get("depth", "upstream")
    assert depth[0] == pytest.approx(0.3, abs=DX) and depth[-1] < depth[0]
    _, q = s.get("discharge", "X1")
    _, d = s.get("depth", "X1")
    _, u = s.get("velocity", "X1")
    _, m = s.get("momentum", "X1")
    np.testing.assert_allclose(m, 2000.0 * q, rtol=1e-6)
    wet = d >= 1e-3
    np.testing.assert_allclose(u[wet], q[wet] / d[wet], rtol=1e-6)
    assert np.all(u[~wet] == 0.0)


def test_final_alpha_field(serial):
    fa = np.load(serial / "final_alpha.npz")
    n = read_json(serial / "run.json")["cells"]
    assert fa["x"].shape == fa["y"].shape == fa["alpha"].shape == (n,)
    assert float(fa["time"]) == pytest.approx(T_END)
    assert fa["alpha"].min() > -1e-3 and fa["alpha"].max() < 1 + 1e-3
    t, v = read_volume(serial / "case")
    assert set(np.round(fa["height"], 6)) == {0.025, round(0.35 / 18, 6)}  # 2 + 18 rows
    assert (fa["alpha"] * fa["width"] * fa["height"]).sum() == pytest.approx(v[-1], rel=1e-6)


def test_mass_is_conserved_before_the_outflow(serial):
    mv = read_json(serial / "run.json")["mud_volume"]
    assert mv["front_at_outflow_s"] is None  # 0.5 s: the surge is still in the flume
    t, v = read_volume(serial / "case")
    assert v[0] == pytest.approx(read_meta(serial / "case")["params"]["reservoir_length"]
                                 * 0.3, rel=0.05)  # the reservoir, to within the cells
    assert np.abs(v / v[0] - 1).max() < 1e-3
    assert mv["max_relative_drift_before_outflow"] < 1e-3


def test_two_ranks_match_serial(serial, parallel):
    meta = read_json(parallel / "run.json")
    assert meta["ranks"] == 2 and meta["decomposition"] == "simple"
    assert (parallel / "case" / "processor1").is_dir()
    log = (parallel / "case" / "log.interFoam").read_text()
    assert "nProcs : 2" in log
    a, b = read_csv(serial / "series.csv"), read_csv(parallel / "series.csv")
    ta, fa_ = a.get("front", "bed")
    tb, fb = b.get("front", "bed")
    n = min(len(ta), len(tb))
    assert np.abs(fa_[:n] - fb[:n]).max() < 0.25 * DX
    ca = a.get("first_contact", "obstacle")[0][0]
    cb = b.get("first_contact", "obstacle")[0][0]
    assert abs(ca - cb) < 0.01
    pa, pb = a.get("pressure_max", "obstacle")[1].max(), b.get("pressure_max", "obstacle")[1]
    assert pb.max() == pytest.approx(pa, rel=0.05)
    _, da = a.get("depth", "upstream")
    _, db = b.get("depth", "upstream")
    assert np.abs(da[:n] - db[:n]).max() < 1e-3


def _gauss_linear_grad(c: np.ndarray, U: np.ndarray, grid: Grid):
    """grad U on interior cells of the block grid, as OpenFOAM's Gauss linear computes it."""
    xf, yf = grid.x_faces(), grid.y_faces()
    xc, yc = 0.5 * (xf[1:] + xf[:-1]), 0.5 * (yf[1:] + yf[:-1])
    ix = np.abs(c[:, 0:1] - xc[None, :]).argmin(axis=1)
    iy = np.abs(c[:, 1:2] - yc[None, :]).argmin(axis=1)
    where = {(i, j): k for k, (i, j) in enumerate(zip(ix, iy))}
    rows, grads = [], []
    for k, (i, j) in enumerate(zip(ix, iy)):
        nb = [where.get(q) for q in ((i - 1, j), (i + 1, j), (i, j - 1), (i, j + 1))]
        if None in nb:
            continue  # a boundary or obstacle neighbour: boundary values enter there

        def face(kn: int, xn: float, xp: float, x_face: float) -> np.ndarray:
            w = (xn - x_face) / (xn - xp)  # linear interpolation weight of the owner
            return w * U[k] + (1 - w) * U[kn]

        ue = face(nb[1], xc[i + 1], xc[i], xf[i + 1])
        uw = face(nb[0], xc[i - 1], xc[i], xf[i])
        un = face(nb[3], yc[j + 1], yc[j], yf[j + 1])
        us = face(nb[2], yc[j - 1], yc[j], yf[j])
        grads.append(np.stack([(ue - uw) / (xf[i + 1] - xf[i]),
                               (un - us) / (yf[j + 1] - yf[j])]))  # d u_j / d x_i
        rows.append(k)
    return np.array(rows), np.array(grads)


def test_viscosity_is_herschel_bulkley_of_the_written_velocity(serial, tmp_path):
    """nu1 written by interFoam == min(nu0, tau0/sr + k sr^(n-1)), sr from the written U.

    nu1 of a step is computed from the velocity at the start of that step, so the run is
    restarted from its last written time for one tiny step that writes nu1.
    """
    case_dir = tmp_path / "restart"
    shutil.copytree(serial / "case", case_dir)
    t0 = T_END
    cd = FoamFile(case_dir / "system" / "controlDict")
    with cd:
        cd["startFrom"] = "latestTime"
        cd["adjustTimeStep"] = False
        cd["deltaT"] = 1e-6
        cd["endTime"] = t0 + 1e-6
        cd["writeControl"] = "timeStep"
        cd["writeInterval"] = 1
    r = subprocess.run(["interFoam"], cwd=case_dir, env=foam_env(), capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stdout[-3000:]
    new = max((d for d in case_dir.iterdir() if d.name.replace(".", "").isdigit()),
              key=lambda d: float(d.name))
    assert float(new.name) > t0
    meta = read_meta(case_dir)
    g = meta["grid"]
    grid = Grid(g["xb"], g["yb"], g["nx"], g["ny"], {tuple(h) for h in g["holes"]},
                g["depth"])
    c = read_field(case_dir, "C", case_dir / "0")
    U = read_field(case_dir, "U", case_dir / f"{t0:g}")[:, :2]
    nu1 = read_field(case_dir, "nu1", new)
    cells, G = _gauss_linear_grad(c, U, grid)
    assert len(cells) > 0.8 * len(c)
    D = 0.5 * (G + G.transpose(0, 2, 1))
    sr = np.sqrt(2.0) * np.sqrt((D ** 2).sum(axis=(1, 2)))  # sqrt(2) |symm(grad U)|
    p = meta["params"]
    expected = np.minimum(p["nu0"], (p["tau0"] + p["k"] * sr ** p["n"]) / np.maximum(sr, 1e-300))
    got = nu1[cells]
    capped = expected >= p["nu0"]
    assert capped.any() and (~capped).any()  # both branches of the law are exercised
    rel = np.abs(got - expected) / expected
    assert rel.max() < 1e-5, (rel.max(), sr[rel.argmax()])
    # and the dynamic viscosity is the case's law: mu = rho nu = min(mu_max, tau_c/sr + K)
    mu = 2000.0 * got[~capped]
    np.testing.assert_allclose(mu, 35.0 / sr[~capped] + 20.0, rtol=1e-5)


def test_resume_continues_from_the_latest_write(serial, tmp_path):
    case = cases.get("slope20_h5", {"foam.dx": DX, "run.t_end": 0.2, "foam.write_interval": 0.1})
    out = tmp_path / "foam"
    run_case(case, out, progress=False)
    first = read_json(out / "run.json")["steps"]
    longer = case.with_overrides({"run.t_end": 0.4})
    meta = run_case(longer, out, progress=False, resume=True)
    assert meta["resumed"] and meta["steps"] > first
    log = (out / "case" / "log.interFoam").read_text()
    assert "from t = 0.2" in log and "Create mesh" in log
    s = read_csv(out / "series.csv")
    t, front = s.get("front", "bed")
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(0.4, abs=1e-6)
    ref_t, ref_front = read_csv(serial / "series.csv").get("front", "bed")
    sel = ref_t <= 0.4 + 1e-9
    np.testing.assert_allclose(front, np.interp(t, ref_t[sel], ref_front[sel]), atol=0.25 * DX)
    with pytest.raises(CaseError, match="different run"):
        run_case(longer.with_overrides({"fluid.yield_stress": 50.0}), out, progress=False,
                 resume=True)


def test_a_failing_solver_is_reported_with_its_log(tmp_path):
    from foam_cases import FlumeParams

    d = tmp_path / "broken"
    write_case(FlumeParams(dx=0.025, t_end=0.05), d)
    fs = FoamFile(d / "system" / "fvSchemes")
    del fs["divSchemes"]["div(rhoPhi,U)"]
    with pytest.raises(FoamError) as e:
        run(d, progress=False)
    msg = str(e.value)
    assert "FOAM FATAL" in msg and "div(rhoPhi,U)" in msg and "log.interFoam" in msg


def test_monitor_catches_blow_up_and_nan():
    m = _Monitor(max_co=0.5)
    m.feed("Courant Number mean: 0.1 max: 0.45\ndeltaT = 0.001\nTime = 0.01\n")
    assert not m.failure and m.steps == 1 and m.t == 0.01
    m.feed("Courant Number mean: 3 max: 250.2\n")
    assert "Courant" in m.failure
    m = _Monitor(max_co=0.5)
    m.feed("DILUPBiCGStab:  Solving for Ux, Initial residual = nan, Final residual = nan\n")
    assert "NaN" in m.failure


def test_missing_openfoam_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.delenv("WM_PROJECT_DIR", raising=False)
    monkeypatch.setenv("PATH", "/nonexistent")
    monkeypatch.setenv("FOAM_BASHRC", str(tmp_path / "no-bashrc"))
    foam_env.cache_clear()
    try:
        with pytest.raises(CaseError, match=r"OpenFOAM \(interFoam\) not found"):
            check_available()
        rc = main(["run", "--case", "slope20_h5", "--code", "foam", "--out",
                   str(tmp_path / "runs")])
        assert rc == 2 and not (tmp_path / "runs").exists()
    finally:
        monkeypatch.undo()
        foam_env.cache_clear()
    assert check_available().startswith("v")
