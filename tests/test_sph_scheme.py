"""Scene specialisation (sph.scheme): each scene's switch word, the same results as the general
path, probes that are not requested are not evaluated, and the window probe sampled inside the
step loop agrees with a direct evaluation."""
from __future__ import annotations

import numpy as np
import pytest

from compare import cases
from compare.case import CaseError
from compare.sph_adapter import probes_of, scene_of
from sph import scheme as sw
from sph.probes import FrontProbe, WindowProbe
from sph.solver import Solver


def _solver(name: str, overrides: dict, only=None, general: bool = False) -> Solver:
    case = cases.get(name, {"sph.threads": 1, "run.snapshot_interval": 0.0, **overrides})
    return Solver(scene_of(case), probes_of(case, only), threads=1, general=general)


def test_switches_drop_terms_that_cannot_apply():
    assert sw.switches(False, True, True, True, False, False, False) == 0
    assert sw.switches(True, False, False, False, False, False, False) == sw.VISCOUS
    assert sw.switches(True, False, True, True, True, False, True) == (
        sw.VISCOUS | sw.IMPLICIT | sw.VARIABLE_MU | sw.OBSTACLES | sw.WINDOW)
    # the implicit scheme exists for the Laplacian form only
    assert sw.switches(True, True, True, False, False, False, False) == sw.VISCOUS | sw.STRESS
    assert sw.describe(sw.VISCOUS | sw.WINDOW) == ["viscous", "window"]


def test_scene_switches():
    water = _solver("dambreak_water", {"run.t_end": 0.01})
    # Newtonian: no apparent viscosity, no obstacle, no window; split ghost velocity and
    # delta-SPH (defaults)
    assert water.scheme == sw.VISCOUS | sw.SPLIT | sw.DIFFUSION
    paper = _solver("dambreak_water", {"run.t_end": 0.01, "sph.density_diffusion": 0.0,
                                       "sph.ghost_velocity": "no_slip",
                                       "sph.neighbour_skin": 0.0})
    assert paper.scheme == sw.VISCOUS
    flume = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.01,
                                   "sph.viscous_scheme": "implicit"})
    assert flume.scheme == (sw.VISCOUS | sw.IMPLICIT | sw.VARIABLE_MU | sw.OBSTACLES | sw.WINDOW
                            | sw.SPLIT | sw.DIFFUSION)
    ref = _solver("slope20_h0", {"sph.dx": 0.02, "run.t_end": 0.01})
    assert not ref.scheme & sw.OBSTACLES and ref.scheme & sw.WINDOW  # the reference window only


def test_specialised_water_matches_general_path():
    """Dropping the terms that are zero for water changes the result by rounding only.

    The two variants are compiled apart, with reassociation allowed (``scheme.FASTMATH``), so
    LLVM may order a sum differently in each. With AVX2 code they came out bit-identical; on
    a Zen 4 VM, whose AVX-512 the vectoriser uses, they differ by up to 3.8e-15 relative in
    x after these 0.02 s (bit-identical again with AVX-512 switched off through
    NUMBA_CPU_FEATURES). A dropped term of any physical size would move them by far more than
    the 1e-12 allowed here."""
    over = {"sph.dx": 0.01, "run.t_end": 0.02}
    fast, slow = _solver("dambreak_water", over), _solver("dambreak_water", over, general=True)
    assert slow.scheme == sw.GENERAL | sw.SPLIT and fast.scheme != slow.scheme
    a, b = fast.run(), slow.run()
    assert a.steps == b.steps > 10
    for name in ("x", "y", "u", "v", "rho"):
        got, want = getattr(a, name), getattr(b, name)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
    # probe rows (t, quantity, probe, value): the step's dt follows the state, so t too
    assert [r[1:3] for r in a.rows] == [r[1:3] for r in b.rows]
    for k in (0, 3):
        got, want = (np.array([r[k] for r in rows], dtype=float) for rows in (a.rows, b.rows))
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


def test_only_requested_probes():
    case = cases.get("slope20_h5", {"sph.dx": 0.02})
    probes = probes_of(case, ("front",))
    assert len(probes) == 1 and isinstance(probes[0], FrontProbe)
    with pytest.raises(CaseError, match="unknown probe kind"):
        probes_of(case, ("front", "everything"))
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.01}, only=("front", "sensors"))
    assert not s.scheme & sw.WINDOW


def test_window_in_the_loop_matches_direct_evaluation():
    """Samples taken inside the compiled loop: at the probe interval, and equal to the window
    statistics computed with numpy from a state."""
    s = _solver("slope20_h5", {"sph.dx": 0.02, "run.t_end": 0.6}, only=("obstacle",))
    res = s.run()
    t = np.array([r[0] for r in res.rows if r[1] == "pressure_max"])
    every = s.window.interval
    # one sample at the end of the first step reaching each due time k * interval (dt is
    # about 3e-4 s here, longer than the interval): never two in one interval, no gap longer
    # than an interval plus a step
    assert np.all(np.diff(np.floor(t / every + 1e-6)) >= 1)
    assert np.all(np.diff(t) < every + 2 * res.dt_max)
    assert len(t) > 0.6 / (every + res.dt_max)
    # the direct evaluation at the final state
    state = s.state()
    # three window widths: at dx = 2 cm the 12 mm window can be empty at a given instant
    probe = WindowProbe("w", every, x_face=s.window.x_face, width=3 * s.window.width,
                        height=s.window.height)
    rows = {q: v for _, q, _, v in probe.sample(state)}
    xf, yf, pf = state.x[: state.nf], state.y[: state.nf], state.p[: state.nf]
    inside = (xf >= probe.x_face - probe.width) & (xf <= probe.x_face) & (yf <= probe.height)
    assert inside.any(), "the flow has reached the obstacle by 0.6 s"
    assert rows["pressure_max"] == pytest.approx(pf[inside].max(), rel=1e-12)
    assert rows["pressure_mean"] == pytest.approx(pf[inside].mean(), rel=1e-12)
    dy = state.dx / 4
    ys = (np.arange(int(np.ceil(probe.height / dy))) + 0.5) * dy
    ys = ys[ys < probe.height]
    sums = state.kernel_sums(np.full_like(ys, probe.x_face), ys, state.p)
    assert rows["force"] == pytest.approx(sums[:, 1].sum() * dy, rel=1e-12)


def test_auto_viscous_scheme_is_implicit_where_the_viscous_limit_would_bind():
    """"auto" (the default): the flume (mu_max = 1000 Pa s) goes implicit, water explicit; an
    explicit choice is kept; the stress operator has no implicit form."""
    def scheme_of(name, **over):
        return scene_of(cases.get(name, {"sph.dx": 0.02, **over})).viscous_scheme
    assert scheme_of("slope20_h5") == "implicit"
    assert scheme_of("dambreak_water", **{"sph.dx": 0.01}) == "explicit"
    assert scheme_of("slope20_h5", **{"sph.viscous_scheme": "explicit"}) == "explicit"
    assert scheme_of("slope20_h5", **{"sph.viscous_operator": "stress"}) == "explicit"
    # the limits themselves: dt_nu = 0.125 rho h^2 / mu against dt_c = cfl h / c
    lo = 0.125 * 2000 * 0.024 ** 2 / (0.25 * 0.024 / 20)  # mu at which they cross, dx 2 cm
    assert scheme_of("slope20_h5", **{"fluid.viscosity_max": 0.9 * lo}) == "explicit"
    assert scheme_of("slope20_h5", **{"fluid.viscosity_max": 1.1 * lo}) == "implicit"
