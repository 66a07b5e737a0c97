"""Write a ready-to-run interFoam (or interIsoFoam) case folder from :class:`FlumeParams`.

The folder is a copy of ``foam_cases/template`` (a complete flume case that runs by hand with
``./Allrun``) whose case-dependent entries are rewritten with foamlib: the mesh blocks, gravity,
the rheology, the reservoir, the time control, the decomposition and the probe locations. The
parameters and the probe layout are saved as ``foam_case.json`` for the runner and the reader.
"""
from __future__ import annotations

import json
import math
import re
import shutil
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from foamlib import DimensionSet, Dimensioned, FoamFile

from .mesh import block_mesh_entries, build_grid
from .params import FlumeParams
from .probes import layout

META = "foam_case.json"
NU = DimensionSet(length=2, time=-1)  # kinematic viscosity
RHO = DimensionSet(mass=1, length=-3)
# interIsoFoam's alpha controls: its interface and surface-cell tolerances, the bounding
# passes and the clipping of alpha to [0, 1], within the ranges of OpenFOAM's own
# interIsoFoam examples (damBreak: 1e-6, 1e-6, 3, 1e-12, clipped; the advection tests 1e-8)
ISO_ADVECTOR = {"isoFaceTol": 1e-8, "surfCellTol": 1e-8, "nAlphaBounds": 3, "snapTol": 1e-12,
                "clip": True}


def template_dir() -> Path:
    """The packaged template case."""
    return Path(str(resources.files(__package__).joinpath("template")))


def write_case(p: FlumeParams, dest: str | Path) -> dict[str, Any]:
    """Create the case folder ``dest`` (must not exist or be empty) and return its metadata.

    Parameters
    ----------
    p : FlumeParams
        Checked with :meth:`FlumeParams.check` first (raises ``ParamError``).
    dest : path
        The case folder to create.

    Returns
    -------
    dict
        ``params`` (as given), ``cells``, ``grid`` (breaks and counts) and ``layout`` (probes).
    """
    p.check()
    dest = Path(dest)
    if dest.exists() and any(dest.iterdir()):
        raise FileExistsError(f"{dest} is not empty")
    grid = build_grid(p)
    lay = layout(grid, p)
    shutil.copytree(template_dir(), dest, dirs_exist_ok=True)
    for junk in ("__pycache__",):
        shutil.rmtree(dest / junk, ignore_errors=True)
    (dest / "case.foam").touch()  # ParaView opens the case through this file

    _mesh(dest, grid, p)
    _physics(dest, p)
    if p.outflow:
        _outflow_pressure(dest, outflow_face_centres(grid), p)
    _control(dest, p, lay)
    _decomposition(dest, p)
    if p.solver == "interIsoFoam":
        fvs = FoamFile(dest / "system" / "fvSolution")
        with fvs:
            for key, value in ISO_ADVECTOR.items():
                fvs["solvers"]['"alpha.*"'][key] = value
    meta = {"params": p.as_dict(), "cells": grid.n_cells,
            "grid": {"xb": grid.xb, "yb": grid.yb, "nx": grid.nx, "ny": grid.ny,
                     "holes": sorted(grid.holes), "depth": grid.depth},
            "layout": lay}
    (dest / META).write_text(json.dumps(meta, indent=1), encoding="utf-8")
    return meta


def read_meta(case_dir: str | Path) -> dict[str, Any]:
    """The metadata saved by :func:`write_case`."""
    return json.loads((Path(case_dir) / META).read_text(encoding="utf-8"))


def _mesh(dest: Path, grid, p: FlumeParams) -> None:
    bm = FoamFile(dest / "system" / "blockMeshDict")
    for key, value in block_mesh_entries(grid, p).items():
        bm[key] = value


def outflow_face_centres(grid) -> np.ndarray:
    """y of the outflow faces in blockMesh's order (block rows bottom up, then cells)."""
    return grid.y_centres()


def air_pressure(p: FlumeParams, x: float, y: np.ndarray) -> np.ndarray:
    """Static pressure of air at rest, rho_air g.x (p = 0 where g.x = 0, at the origin)."""
    return p.rho_air * (p.gravity[0] * x + p.gravity[1] * np.asarray(y))


def nonuniform_scalars(values: np.ndarray) -> str:
    """A patch field's ``nonuniform List<scalar>`` as text: foamlib would write a plain list,
    which a patch field does not accept."""
    return (f"nonuniform List<scalar> {len(values)}\n        (\n"
            + "".join(f"            {v:.10g}\n" for v in values) + "        )")


def _outflow_pressure(dest: Path, y: np.ndarray, p: FlumeParams) -> None:
    path = dest / "0.orig" / "p_rgh"
    field = nonuniform_scalars(air_pressure(p, p.length, y))
    text = path.read_text()
    entry = re.compile(r"(\n    outflow\s*\{\s*type\s+prghPressure;\s*p\s+)[^;]*;", re.S)
    text, n = entry.subn(lambda m: m.group(1) + field + ";", text)
    if n != 1:
        raise RuntimeError(f"{path}: no prghPressure outflow entry in the template")
    path.write_text(text)


def _physics(dest: Path, p: FlumeParams) -> None:
    FoamFile(dest / "constant" / "g")["value"] = [p.gravity[0], p.gravity[1], 0.0]
    tp = FoamFile(dest / "constant" / "transportProperties")
    with tp:  # one write for all edits; entries edited in place keep the template's layout
        if p.rheology == "herschel_bulkley" and p.phase == "mud":
            coeffs = tp["mud"]["HerschelBulkleyCoeffs"]
            coeffs["k"] = Dimensioned(p.k, NU)
            coeffs["n"] = Dimensioned(p.n, DimensionSet())
            coeffs["tau0"] = Dimensioned(p.tau0, DimensionSet(length=2, time=-2))
            coeffs["nu0"] = Dimensioned(p.nu0, NU)
            tp["mud"]["rho"] = Dimensioned(p.rho, RHO)
        else:
            if p.rheology == "herschel_bulkley":
                mud: dict[str, Any] = {"transportModel": "HerschelBulkley",
                                       "HerschelBulkleyCoeffs": {
                                           "k": Dimensioned(p.k, NU),
                                           "n": Dimensioned(p.n, DimensionSet()),
                                           "tau0": Dimensioned(p.tau0,
                                                               DimensionSet(length=2, time=-2)),
                                           "nu0": Dimensioned(p.nu0, NU)}}
            else:
                mud = {"transportModel": "Newtonian", "nu": Dimensioned(p.nu, NU)}
            mud["rho"] = Dimensioned(p.rho, RHO)
            del tp["mud"]
            tp["phases"] = [p.phase, "air"]
            tp[p.phase] = mud
        tp["air"]["nu"] = Dimensioned(p.nu_air, NU)
        tp["air"]["rho"] = Dimensioned(p.rho_air, RHO)
        tp["sigma"] = Dimensioned(p.sigma, DimensionSet(mass=1, time=-2))
    alpha = f"alpha.{p.phase}"
    if p.phase != "mud":
        (dest / "0.orig" / "alpha.mud").rename(dest / "0.orig" / alpha)
        FoamFile(dest / "0.orig" / alpha).header["object"] = alpha
    sf = FoamFile(dest / "system" / "setFieldsDict")
    with sf:
        sf["defaultFieldValues"] = ["volScalarFieldValue", alpha, 0]
        sf["regions"] = ["boxToCell", {
            # A tuple is written as two tokens, "box (x y z) (x y z);", as topoSet expects.
            "box": ([-1.0, -1.0, -1.0], [p.reservoir_length, p.reservoir_depth, 1.0]),
            "fieldValues": ["volScalarFieldValue", alpha, 1]}]


def _control(dest: Path, p: FlumeParams, lay: dict[str, Any]) -> None:
    alpha = f"alpha.{p.phase}"
    every_output = {"writeControl": "adjustableRunTime", "writeInterval": p.output_interval}
    functions: dict[str, Any] = {
        # alpha along the first row of cells: the front is its 0.5 crossing.
        "front": {"type": "probes", "libs": ["libsampling.so"], **every_output,
                  "fields": [alpha], "probeLocations": lay["front"]["points"]},
        # Columns of cells either side of each sensor (and at the upstream wall).
        "sensors": {"type": "probes", "libs": ["libsampling.so"], **every_output,
                    "fields": [alpha, "U"], "probeLocations": lay["sensors"]["points"]},
        # Mud volume, for the conservation check.
        "mudVolume": {"type": "volFieldValue", "libs": ["libfieldFunctionObjects.so"],
                      **every_output, "log": False, "writeFields": False, "regionType": "all",
                      "operation": "volIntegrate", "fields": [alpha]},
    }
    if lay["window"] is not None:
        # The pressure window every time step: p is the static pressure, gauge because the
        # open boundaries hold p = 0 (p_rgh would subtract the hydrostatic rho g.x).
        functions["window"] = {"type": "probes", "libs": ["libsampling.so"],
                               "writeControl": "timeStep", "writeInterval": 1,
                               "fields": ["p", alpha],
                               "probeLocations": lay["window"]["points"]}
    (dest / "system" / "sampling").write_text(_sampling_text(functions), encoding="utf-8")
    cd = FoamFile(dest / "system" / "controlDict")
    with cd:
        cd["application"] = p.solver  # Allrun and the runner start what this names
        cd["endTime"] = p.t_end
        # A whole number of write intervals up to endTime, so the final state is written.
        cd["writeInterval"] = p.t_end / math.ceil(p.t_end / p.write_interval - 1e-9)
        cd["maxCo"] = p.max_co
        cd["maxAlphaCo"] = p.max_alpha_co
        cd["maxDeltaT"] = p.max_delta_t
        # The first step: small against the Courant limit of the first motions.
        cd["deltaT"] = min(1e-4, p.max_delta_t)


def _sampling_text(functions: dict[str, Any]) -> str:
    """system/sampling, included by controlDict's ``functions``: one point per line.

    Kept out of controlDict because the probe lists are long: the runner edits controlDict
    with foamlib, which would otherwise re-parse thousands of points on every edit.
    """
    lines = ["// Function objects of the flume (written by foam_cases.generate); included by",
             "// system/controlDict. Every probe sits at a cell centre.", ""]
    for name, fo in functions.items():
        lines += [name, "{"]
        for key, value in fo.items():
            if key == "probeLocations":
                lines += ["    probeLocations", "    ("]
                lines += [f"        ({x:.9g} {y:.9g} {z:.9g})" for x, y, z in value]
                lines += ["    );"]
            else:
                text = FoamFile.dumps(value, ensure_header=False).decode()
                lines.append(f"    {key:<16s}{text};")
        lines += ["}", ""]
    return "\n".join(lines)


def _decomposition(dest: Path, p: FlumeParams) -> None:
    dp = FoamFile(dest / "system" / "decomposeParDict")
    with dp:
        dp["numberOfSubdomains"] = p.ranks
        dp["simpleCoeffs"] = {"n": [p.ranks, 1, 1], "delta": 0.001}
