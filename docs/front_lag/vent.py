"""vent.py OUT_DIR [--air-only] [key=value ...]: slope20_h5 with interFoam, the obstacle's lee
face open.

An experiment, not a case option. In 2D the air that the nappe seals under the mud past the
obstacle cannot escape (section 3 of docs/front_lag.md); in a real flume it leaves sideways.
Here the obstacle's downstream face becomes a patch open to the atmosphere (p_rgh from the
static pressure of air at rest, face by face, as at the outflow; U pressureInletOutletVelocity;
alpha inletOutlet with air coming in), so the cavity under the nappe breathes through it.
Mud that reaches that face can leave through it too: the run's mud volume says how much did.

The run goes through compare's own VOF adapter (``compare.foam_adapter.run_case``), so
OUT_DIR gets series.csv and run.json (trapped_air included) as for any run; the overrides are
the case keys of ``compare run --set`` (e.g. foam.dx=0.01 run.t_end=3 foam.ranks=2). Then put
an SPH run of the same case beside it as OUT_DIR/../sph and ``compare report`` the folder.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

from foamlib import FoamFile

from compare import cases, foam_adapter
from compare.case import parse_override
from foam_cases import FlumeParams, generate
from foam_cases.mesh import build_grid

VENT = "obstacleLee"


def open_lee_face(case_dir: Path, air_only: bool = False) -> int:
    """Move the obstacle's downstream face from the ``obstacle`` wall to a patch ``VENT``
    open to the atmosphere; returns its face count (cells up the face). With ``air_only``
    alpha is held at 0 on the face (fixedValue), so the alpha flux through it is nil and
    only air crosses it; otherwise mud may leave too (inletOutlet)."""
    meta = generate.read_meta(case_dir)
    p = FlumeParams(**meta["params"])
    x_lee = p.obstacle_x + p.obstacle_thickness
    bm = FoamFile(case_dir / "system" / "blockMeshDict")
    points = bm["vertices"]
    boundary = [list(e) for e in bm["boundary"]]
    for name, spec in boundary:
        if name == "obstacle":
            lee = [f for f in spec["faces"] if all(abs(points[v][0] - x_lee) < 1e-12 for v in f)]
            spec["faces"] = [f for f in spec["faces"] if f not in lee]
    if len(lee) != 1:
        raise SystemExit(f"{case_dir}: expected one lee face block, found {len(lee)}")
    boundary.insert(3, [VENT, {"type": "patch", "faces": lee}])
    bm["boundary"] = [tuple(e) for e in boundary]
    grid = build_grid(p)
    ny = grid.ny[0]  # the lee face spans the grid's lowest block row, bottom up
    field = generate.nonuniform_scalars(generate.air_pressure(p, x_lee, grid.y_centres()[:ny]))
    entries = {
        "p_rgh": f"type prghPressure; p {field}; value uniform 0;",
        "U": "type pressureInletOutletVelocity; value uniform (0 0 0);",
        f"alpha.{p.phase}": ("type fixedValue; value uniform 0;" if air_only else
                             "type inletOutlet; inletValue uniform 0; value uniform 0;"),
    }
    for name, body in entries.items():
        path = case_dir / "0.orig" / name
        text = path.read_text()
        text, n = re.subn(r"(\nboundaryField\s*\{)", lambda m: m.group(1)
                          + f"\n    {VENT}\n    {{\n        {body}\n    }}", text, count=1)
        if n != 1:
            raise SystemExit(f"{path}: no boundaryField")
        path.write_text(text)
    return ny


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__)
        return 2
    out = Path(argv[0])
    air_only = "--air-only" in argv[1:]
    overrides = dict(parse_override(a) for a in argv[1:] if a != "--air-only")
    case = cases.get("slope20_h5", overrides)
    plain = generate.write_case

    def write_vented(p, dest):  # the adapter's write_case, then the lee face opened
        meta = plain(p, dest)
        print(f"vent: {open_lee_face(Path(dest), air_only)} faces on the obstacle's lee"
              + (", air only" if air_only else ""), flush=True)
        return meta

    foam_adapter.write_case = write_vented
    doc = foam_adapter.run_case(case, out)
    mv, air = doc["mud_volume"], doc["trapped_air"]
    print(f"vent: {doc['wall_time_s']:.0f} s; mud volume {mv['initial_m2']:.6g} -> "
          f"{mv['final_m2']:.6g} m2 (drift before outflow "
          f"{mv['max_relative_drift_before_outflow']:.2%}); "
          f"trapped air at most {air['max_share']:.1%} of the mud at {air['t_max']} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
