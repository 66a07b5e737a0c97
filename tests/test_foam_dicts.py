"""Generated OpenFOAM dictionaries: they parse with foamlib and with PyFoam, and hold the case.

These need no OpenFOAM installation except the mesh check at the end.
"""
from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from foamlib import FoamFile
from PyFoam.RunDictionary.ParsedParameterFile import ParsedParameterFile

from compare import cases
from compare.case import CaseError
from compare.cli import main
from compare.foam_adapter import to_params
from foam_cases import FlumeParams, ParamError, template_dir, write_case
from foam_util import needs_foam

pytestmark = pytest.mark.foam

FRAGMENTS = {"sampling"}  # included into controlDict: no FoamFile header of its own


def _dict_files(case_dir: Path) -> list[Path]:
    out = []
    for sub in ("system", "constant", "0.orig"):
        out += sorted(p for p in (case_dir / sub).iterdir() if p.is_file())
    return out


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("dicts")
    out = {}
    for name, dx in (("slope20_h5", 0.025), ("slope10_h0", 0.025), ("dambreak_water", 0.02)):
        case = cases.get(name, {"foam.dx": dx, "foam.ranks": 2, "sph.dx": 0.01})
        write_case(to_params(case), root / name)
        out[name] = root / name
    iso = cases.get("slope20_h5", {"foam.dx": 0.025, "foam.solver": "interIsoFoam"})
    write_case(to_params(iso), root / "iso")
    out["iso"] = root / "iso"
    # A short flume with every feature and few probes (see below).
    write_case(FlumeParams(length=0.8, height=0.2, reservoir_length=0.2, reservoir_depth=0.1,
                           obstacle_x=0.5, window=(0.488, 0.5, 0.05), sensors=[0.6, 0.7],
                           dx=0.025), root / "small")
    out["small"] = root / "small"
    out["template"] = template_dir()
    return out


# foamlib 1.7.10 parses a list of vectors in quadratic time (40 points: 1.6 s, 700: minutes),
# and system/sampling holds one probe per cell along the bed: foamlib reads it in the small
# flume only; PyFoam reads it everywhere.
@pytest.mark.parametrize("name", ["slope20_h5", "slope10_h0", "dambreak_water", "small",
                                  "template", "iso"])
def test_every_dictionary_parses_with_foamlib_and_pyfoam(generated, name):
    files = _dict_files(generated[name])
    assert len(files) >= 12
    for path in files:
        p = ParsedParameterFile(str(path), noHeader=path.name in FRAGMENTS)
        assert set(p.content.keys()) - {"FoamFile"}, path
        if path.name in FRAGMENTS and name != "small":
            continue
        d = FoamFile(path).as_dict()
        assert set(p.content.keys()) - {"FoamFile"} == set(d) - {"FoamFile"}, path


def test_probe_points_read_back(generated):
    from foam_cases import read_meta

    lay = read_meta(generated["small"])["layout"]
    fns = FoamFile(generated["small"] / "system" / "sampling")
    for fo in ("front", "sensors", "window"):
        got = np.array([list(map(float, p)) for p in fns[fo]["probeLocations"]])
        assert got.shape == (len(lay[fo]["points"]), 3)
        assert np.abs(got - np.array(lay[fo]["points"])).max() < 1e-9
        pp = ParsedParameterFile(str(generated["small"] / "system" / "sampling"),
                                 noHeader=True)[fo]["probeLocations"]
        assert np.abs(np.array([list(map(float, p)) for p in pp]) - got).max() < 1e-12


def test_values_follow_the_case(generated):
    case = cases.get("slope20_h5")
    d = generated["slope20_h5"]
    g = ParsedParameterFile(str(d / "constant" / "g"))["value"]
    theta = math.atan(0.2)
    assert g[0] == pytest.approx(9.81 * math.sin(theta), rel=1e-9)
    assert g[1] == pytest.approx(-9.81 * math.cos(theta), rel=1e-9)
    hb = FoamFile(d / "constant" / "transportProperties")["mud"]["HerschelBulkleyCoeffs"]
    rho = case.fluid.density
    assert hb["k"].value == pytest.approx(case.fluid.consistency / rho)
    assert hb["tau0"].value == pytest.approx(case.fluid.yield_stress / rho)
    assert hb["nu0"].value == pytest.approx(case.fluid.viscosity_max / rho)
    assert hb["n"].value == 1.0
    fv = ParsedParameterFile(str(d / "system" / "fvSolution"))
    assert fv["PIMPLE"]["momentumPredictor"] in (True, "yes", "on")
    assert "UFinal" in fv["solvers"]
    cd = FoamFile(d / "system" / "controlDict")
    assert cd["endTime"] == case.run.t_end
    assert cd["maxCo"] == case.foam.max_co
    dp = FoamFile(d / "system" / "decomposeParDict")
    assert dp["numberOfSubdomains"] == 2 and dp["method"] == "simple"
    fns = ParsedParameterFile(str(d / "system" / "sampling"), noHeader=True)
    assert set(fns.content) == {"front", "sensors", "mudVolume", "window"}
    assert fns["window"]["writeControl"] == "timeStep"
    assert list(fns["window"]["fields"]) == ["p", "alpha.mud"]  # gauge p, not p_rgh
    names = [b[0] for b in FoamFile(d / "system" / "blockMeshDict")["boundary"]]
    assert names == ["bed", "upstreamWall", "obstacle", "atmosphere", "outflow", "frontAndBack"]


def test_the_solver_follows_the_case(generated, tmp_path):
    """interFoam by default; interIsoFoam with isoAdvector's alpha controls, which Allrun
    and the runner start (controlDict's application)."""
    from foam_cases.generate import ISO_ADVECTOR

    for name, solver in (("slope20_h5", "interFoam"), ("iso", "interIsoFoam")):
        assert FoamFile(generated[name] / "system" / "controlDict")["application"] == solver
        alpha = FoamFile(generated[name] / "system" / "fvSolution")["solvers"]['"alpha.*"']
        assert alpha["cAlpha"] == 1  # read by both (unused by isoAdvector)
        for key, value in ISO_ADVECTOR.items():
            assert alpha.get(key) == (value if solver == "interIsoFoam" else None), key
    assert "$app" in (generated["iso"] / "Allrun").read_text()
    with pytest.raises(ParamError, match="solver must be"):
        FlumeParams(solver="interIso").check()
    rc = main(["run", "--case", "slope20_h5", "--code", "foam", "--set",
               "foam.solver=isoFoam", "--out", str(tmp_path / "runs")])
    assert rc == 2 and not (tmp_path / "runs").exists()


def test_newtonian_water_column(generated):
    tp = FoamFile(generated["dambreak_water"] / "constant" / "transportProperties")
    assert tp["mud"]["transportModel"] == "Newtonian"
    assert tp["mud"]["nu"].value == pytest.approx(1e-6)
    names = [b[0] for b in FoamFile(generated["dambreak_water"] / "system" /
                                    "blockMeshDict")["boundary"]]
    assert "downstreamWall" in names and "outflow" not in names and "obstacle" not in names
    fns = ParsedParameterFile(str(generated["dambreak_water"] / "system" / "sampling"),
                              noHeader=True)
    assert "window" not in fns.content


def test_too_coarse_for_the_obstacle_is_a_case_error(tmp_path):
    with pytest.raises(CaseError, match="at least 2"):
        to_params(cases.get("slope20_h1", {"foam.dx": 0.006}))
    with pytest.raises(ParamError):
        write_case(FlumeParams(dx=0.03), tmp_path / "x")  # 5 cm obstacle, 1.7 cells
    assert not (tmp_path / "x").exists()
    # through the command line: exit 2, one line, nothing written
    rc = main(["run", "--case", "slope20_h1", "--code", "foam", "--set", "foam.dx=0.006",
               "--out", str(tmp_path / "runs")])
    assert rc == 2
    assert not (tmp_path / "runs").exists()


def test_h0_records_the_reference_window():
    from foam_cases.mesh import build_grid
    from foam_cases.probes import layout

    for dx, columns in ((0.005, [0.9925, 0.9975]), (0.025, [0.9875])):
        p = to_params(cases.get("slope10_h0", {"foam.dx": dx}))
        assert p.obstacle_height == 0 and p.window == pytest.approx((0.988, 1.0, 0.05))
        win = layout(build_grid(p), p)["window"]
        xs = sorted({round(pt[0], 6) for pt in win["points"]})
        # cells whose centres lie in the 12 mm window; at 25 mm none does: the face column
        assert xs == pytest.approx(columns)
        assert max(pt[1] for pt in win["points"]) < 0.05
        assert sum(win["face_dy"]) == pytest.approx(0.05)  # force over 0..5 cm


@needs_foam
def test_blockmesh_accepts_the_generated_mesh(tmp_path):
    from foam_cases.runner import foam_env

    d = tmp_path / "mesh"
    write_case(to_params(cases.get("slope20_h5", {"foam.dx": 0.01})), d)
    r = subprocess.run(["blockMesh"], cwd=d, env=foam_env(), capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-2000:]
    r = subprocess.run(["checkMesh"], cwd=d, env=foam_env(), capture_output=True, text=True)
    assert "Mesh OK." in r.stdout, r.stdout[-2000:]
    # 3 m x 0.4 m at 10 mm minus the 1 cm x 5 cm obstacle: 12000 - 5 cells
    assert re.search(r"^\s*cells:\s*11995$", r.stdout, re.M), r.stdout[-2000:]
    boundary = FoamFile(d / "constant" / "polyMesh" / "boundary")
    assert "obstacle" in str(boundary.as_dict())


def test_a_run_written_before_the_solver_choice_resumes_as_interfoam():
    """Cases written before ``foam.solver`` existed lack the key: they are the interFoam run
    (``--resume`` accepts them), and never an interIsoFoam one."""
    from compare.foam_adapter import _same_run

    new = to_params(cases.get("slope20_h5")).as_dict()
    old = {k: v for k, v in new.items() if k != "solver"}
    assert _same_run(old, new) and _same_run(new, old)
    assert not _same_run(old, {**new, "solver": "interIsoFoam"})
