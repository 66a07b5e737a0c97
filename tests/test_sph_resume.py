"""Checkpoint and resume of an SPH run: a run interrupted and resumed from its checkpoint gives
the same series as an uninterrupted one (one thread: the same arithmetic in the same order)."""
import numpy as np
import pytest

from compare import cases
from compare.series import read_csv
from compare.sph_adapter import _save_checkpoint, probes_of, run_case, scene_of
from sph.solver import Solver

OVER = {"sph.dx": 0.01, "run.t_end": 0.06, "run.snapshot_interval": 0.0, "sph.threads": 1,
        "sph.viscous_scheme": "implicit"}


def test_resumed_run_matches_uninterrupted(tmp_path):
    case = cases.get("slope20_h5", OVER)
    run_case(case, tmp_path / "whole", progress=False)
    # the same run interrupted (as Ctrl-C would) after a few chunks, then resumed
    part = tmp_path / "part"
    part.mkdir()
    solver = Solver(scene_of(case), probes_of(case), threads=1)
    calls = []

    def checkpoint(s):
        _save_checkpoint(part, case, s, None)
        calls.append(s.t)
        if len(calls) == 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        solver.run(checkpoint=checkpoint, checkpoint_every=0.0)
    assert 0 < calls[-1] < case.run.t_end
    meta = run_case(case, part, progress=False, resume=True)
    assert not (part / "checkpoint.pkl").exists()
    a, b = read_csv(tmp_path / "whole" / "series.csv"), read_csv(part / "series.csv")
    for key in a.keys():
        ta, va = a.get(*key)
        tb, vb = b.get(*key)
        assert np.array_equal(ta, tb) and np.array_equal(va, vb), key
    assert meta["steps"] > 0


def test_resume_without_checkpoint_is_refused(tmp_path):
    from compare.case import CaseError
    with pytest.raises(CaseError, match="nothing to resume"):
        run_case(cases.get("slope20_h5", OVER), tmp_path, progress=False, resume=True)
