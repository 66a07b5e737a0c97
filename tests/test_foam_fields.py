"""Alpha fields at the write times, reconstructed or only in processor folders (hand-written
field files on a generated case; no OpenFOAM needed)."""
from __future__ import annotations

import numpy as np
import pytest

from foam_cases import FlumeParams, write_case
from foam_cases.reader import alpha_at, final_alpha, write_times

pytestmark = pytest.mark.foam
HEADER = ("FoamFile\n{{\n    version 2.0;\n    format ascii;\n    class {cls};\n"
          "    object {obj};\n}}\n")


def _field(path, cls, obj, values, vector=False):
    path.parent.mkdir(parents=True, exist_ok=True)
    kind = "vector" if vector else "scalar"
    body = "\n".join(f"({v[0]:.9g} {v[1]:.9g} {v[2]:.9g})" if vector else f"{v:.9g}"
                     for v in values)
    path.write_text(HEADER.format(cls=cls, obj=obj) +
                    f"dimensions [0 0 0 0 0 0 0];\ninternalField nonuniform List<{kind}> "
                    f"{len(values)}\n(\n{body}\n);\nboundaryField\n{{\n}}\n")


def _labels(path, values):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(HEADER.format(cls="labelList", obj="cellProcAddressing") +
                    f"{len(values)}\n(\n" + "\n".join(map(str, values)) + "\n)\n")


@pytest.fixture
def case_dir(tmp_path):
    d = tmp_path / "case"
    meta = write_case(FlumeParams(length=0.8, height=0.2, reservoir_length=0.2,
                                  reservoir_depth=0.1, obstacle_x=0.5,
                                  window=(0.488, 0.5, 0.05), sensors=[0.6, 0.7], dx=0.025), d)
    n = meta["cells"]
    rng = np.random.default_rng(1)
    centres = np.column_stack([rng.uniform(0, 0.8, n), rng.uniform(0, 0.2, n), np.zeros(n)])
    _field(d / "0" / "C", "volVectorField", "C", centres, vector=True)
    # two ranks: even global cells on rank 0, odd on rank 1, fields at 0.5 and 1 s
    for rank in (0, 1):
        cells = np.arange(rank, n, 2)
        _labels(d / f"processor{rank}" / "constant" / "polyMesh" / "cellProcAddressing", cells)
        for t in ("0.5", "1"):
            _field(d / f"processor{rank}" / t / "alpha.mud", "volScalarField", "alpha.mud",
                   cells / n + float(t))
    # the latest time reconstructed, as the runner leaves it
    _field(d / "1" / "alpha.mud", "volScalarField", "alpha.mud", np.arange(n) / n + 1.0)
    return d, n, centres


def test_write_times_and_gathered_fields(case_dir):
    d, n, centres = case_dir
    assert write_times(d) == [0.0, 0.5, 1.0]
    a = alpha_at(d, 0.5)
    assert float(a["time"]) == 0.5
    assert a["alpha"] == pytest.approx(np.arange(n) / n + 0.5)  # every cell in its place
    assert a["x"] == pytest.approx(centres[:, 0]) and a["y"] == pytest.approx(centres[:, 1])
    fin = final_alpha(d)
    assert float(fin["time"]) == 1.0
    assert alpha_at(d, 1.0)["alpha"] == pytest.approx(fin["alpha"])
    assert alpha_at(d, 0.25) is None  # no field written then


def test_a_processor_folder_missing_cells_is_an_error(case_dir):
    d, n, _ = case_dir
    _labels(d / "processor1" / "constant" / "polyMesh" / "cellProcAddressing",
            np.arange(1, n, 2)[:-1])
    _field(d / "processor1" / "0.5" / "alpha.mud", "volScalarField", "alpha.mud",
           np.zeros(len(np.arange(1, n, 2)) - 1))
    with pytest.raises(ValueError, match="do not cover every cell"):
        alpha_at(d, 0.5)
