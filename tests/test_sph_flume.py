"""The flume (slope20_h5) at a coarse resolution past the impact: mass conserved exactly but for
the outflow, no particle in the obstacle or below the bed, the window sees the impact; and the
output layout of `compare run --code sph` (series.csv, run.json, VTK snapshots)."""
import json

import meshio
import numpy as np
import pytest

from compare.cli import main
from compare.series import read_csv

DX, T_END = 0.01, 0.6  # the VOF front reaches the obstacle (1 m) at 0.37 s


@pytest.fixture(scope="module")
def flume_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs")
    rc = main(["run", "--case", "slope20_h5", "--code", "sph", "--dx", str(DX), "--t-end",
               str(T_END), "--out", str(out), "--quiet", "--set", "run.snapshot_interval=0.3"])
    assert rc == 0
    return out / "slope20_h5" / "sph"


def test_output_layout(flume_run):
    meta = json.loads((flume_run / "run.json").read_text())
    for key in ("case", "dx", "fluid_particles_initial", "ghost_particles_last", "steps",
                "wall_time_s", "particle_steps_per_s", "binding_limit", "versions"):
        assert key in meta, key
    # mu_max = 1000 Pa s: the explicit viscous limit would bind, so "auto" runs the implicit
    # scheme, and the acoustic limit binds
    assert meta["viscous_scheme"] == "implicit" and meta["viscous_scheme_asked"] == "auto"
    assert meta["binding_limit"] == "acoustic"
    assert meta["t_end"] == pytest.approx(T_END)
    final = meshio.read(flume_run / "final.vtu")
    for field in ("pressure", "velocity", "density", "viscosity"):
        assert field in final.point_data
    assert len(final.points) == meta["fluid_particles_final"]
    assert (flume_run / "snapshots.pvd").exists()
    snaps = sorted((flume_run / "snapshots").glob("*.vtu"))
    assert len(snaps) == 3  # t = 0, 0.3, 0.6
    # each point's particle: the scene's order at t = 0, column order after the rebuilds
    first, ids = meshio.read(snaps[0]).point_data["id"], final.point_data["id"]
    assert np.array_equal(first, np.arange(meta["fluid_particles_initial"]))
    assert len(np.unique(ids)) == len(ids) and ids.min() >= 0 and ids.max() < len(first)
    assert not np.array_equal(ids, np.sort(ids))


def test_mass_and_walls(flume_run):
    meta = json.loads((flume_run / "run.json").read_text())
    assert meta["mass_final"] + meta["mass_out"] == pytest.approx(meta["mass_initial"],
                                                                  rel=1e-12)
    pts = meshio.read(flume_run / "final.vtu").points
    x, y = pts[:, 0], pts[:, 1]
    assert y.min() >= 0.0
    inside = (x > 1.0) & (x < 1.01) & (y < 0.05)
    assert not inside.any()
    # the guard that pushes particles back out of walls must stay a rare event
    assert meta["clamped"] < 1e-3 * meta["steps"] * meta["fluid_particles_initial"]


def test_series_has_every_probe(flume_run):
    s = read_csv(flume_run / "series.csv")
    keys = set(s.keys())
    for probe in ("X1", "X2", "X3", "Xobs"):
        for q in ("depth", "discharge", "velocity", "momentum", "integrated_momentum",
                  "kinetic_energy"):
            assert (q, probe) in keys
    for q in ("pressure_max", "pressure_mean", "force", "impulse", "first_contact"):
        assert (q, "obstacle") in keys
    assert ("front", "bed") in keys and ("depth", "upstream") in keys


def test_impact_is_seen(flume_run):
    s = read_csv(flume_run / "series.csv")
    t, front = s.get("front", "bed")
    assert front[0] == pytest.approx(0.45)  # last particle centre 0.45 - dx/2, plus dx/2
    assert front.max() > 0.99 and np.all(np.diff(front) > -0.05)  # at the obstacle face
    contact = s.get("first_contact", "obstacle")[1]
    assert len(contact) == 1 and 0.2 < contact[0] < T_END
    tp, pmax = s.get("pressure_max", "obstacle")
    assert pmax[tp < contact[0]].max() == 0.0 and pmax.max() > 500.0
    tf, force = s.get("force", "obstacle")
    assert force.max() > 0.0


def test_bed_layer_stays_weakly_compressible(flume_run):
    """Weak compressibility: rho/rho0 - 1 ~ Ma^2 + g H0 / c^2 = (2.5/20)^2 + 9.81 * 0.3 / 20^2,
    2.3 % here; allow twice that in the layer within h of the bed, upstream of the obstacle's
    influence (x < 0.9 m). With the paper's no-slip ghost velocity in the continuity sum that
    layer reached 1.16 rho0 (slope20_h5, dx = 1 cm, implicit viscosity, 0.6 s); with the split
    one, 1.02. (At the obstacle face it is still 1.06: not gated here.)"""
    bound = 2 * ((2.5 / 20.0) ** 2 + 9.81 * 0.3 / 20.0 ** 2)
    for vtu in sorted((flume_run / "snapshots").glob("*.vtu")):
        m = meshio.read(vtu)
        x, y = m.points[:, 0], m.points[:, 1]
        layer = (y < 1.2 * DX) & (x < 0.9)
        ratio = m.point_data["density"][layer] / 2000.0
        assert ratio.max() - 1.0 < bound, (vtu.name, ratio.max())
