"""compare.snapshots: which times, where the VOF side comes from, and the off-screen image."""
import numpy as np
import pytest

from compare import cases, snapshots
from compare.snapshots import Frame, frames, pick_times, render_image, renderer
from sph.vtk import SnapshotWriter, write_vtu

CASE = cases.get("slope20_h5")


def test_times_near_the_targets_then_the_final_state():
    every_half = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 10.0]
    assert pick_times(every_half, 10.0) == [0.5, 1.0, 2.0, 10.0]  # none near 0.25
    assert pick_times([0.0, 0.25, 0.5, 0.75, 1.0, 2.0, 3.0], 3.0) == [0.5, 1.0, 2.0, 3.0]
    assert pick_times([0.0, 0.5001, 0.6], 0.6) == [0.5001, 0.6]
    # snapshots every 0.3 s: 0.3 is within a quarter of 0.25, 0.6 of 0.5, 0.9 of 1
    assert pick_times([0.0, 0.3, 0.6, 0.9], 0.9) == [0.3, 0.6, 0.9]
    # no target in a short run: spread over what there is
    assert pick_times([0.0, 0.05, 0.1, 0.15], 0.15) == [0.05, 0.1, 0.15]
    assert pick_times([], None) == []


def _particles(x0=0.2, x1=0.9, top=0.08):
    x, y = np.meshgrid(np.linspace(x0, x1, 40), np.linspace(0.002, top, 8))
    x, y = x.ravel(), y.ravel()
    return x, y, 2000 * 9.6 * (top - y)


def _sph_run(folder, times):
    w = SnapshotWriter(folder)
    for t in times:
        x, y, p = _particles()
        z = np.zeros_like(x)
        w.write(t, x, y, z, z, z + 2000, p, z)
    w.close()
    x, y, p = _particles()
    z = np.zeros_like(x)
    write_vtu(folder / "final.vtu", x, y, z, z, z + 2000, p, z)


def _alpha(t, front=1.0, depth=0.06):
    cx, cy = np.meshgrid(np.arange(0.0025, 1.5, 0.005), np.arange(0.0025, 0.2, 0.005))
    a = ((cx < front) & (cy < depth)).astype(float)
    return {"x": cx.ravel(), "y": cy.ravel(), "alpha": a.ravel(), "time": np.array(t),
            "dx": np.array(0.005)}


def test_vof_from_the_final_field_or_marked_as_a_baseline(tmp_path):
    sph, foam = tmp_path / "sph", tmp_path / "foam"
    _sph_run(sph, [0.0, 0.5, 1.0])
    foam.mkdir()
    np.savez(foam / "final_alpha.npz", **_alpha(1.0))
    frs = frames(sph, 1.0, foam)
    assert [f.t for f in frs] == [0.5, 1.0]
    assert frs[0].vof is None and "no VOF field" not in frs[0].vof_note
    assert "not stored with the baseline" in frs[0].vof_note  # no case/ folder: a baseline
    assert frs[1].vof is not None and "alpha = 0.5" in frs[1].vof_note
    assert len(frs[1].particles["x"]) == 320


def test_captions_say_how_the_snapshots_were_drawn(tmp_path, monkeypatch):
    sph, foam = tmp_path / "sph", tmp_path / "foam"
    _sph_run(sph, [0.0, 0.5])
    foam.mkdir()
    np.savez(foam / "final_alpha.npz", **_alpha(0.5))
    monkeypatch.setattr(snapshots, "renderer", lambda: ("matplotlib", "no OpenGL here"))
    figs = snapshots.report_figures(sph, 0.5, foam, None, CASE)
    assert len(figs) == 1
    assert "drawn with matplotlib: no OpenGL here" in figs[0][1]
    assert "VOF alpha = 0.5" in figs[0][1] and "vertical scale x2" in figs[0][1]


def test_pyvista_image_has_the_particles_and_the_vof_line():
    engine, why = renderer()
    if engine != "pyvista":
        pytest.skip(why)
    x, y, p = _particles(0.2, 0.6, 0.08)
    fr = Frame(0.5, {"x": x, "y": y, "pressure": p}, _alpha(0.5, front=1.0, depth=0.06),
               "")
    box = (0.0, 1.5, -0.01, 0.2)
    img = render_image(fr, box, (0.0, 2.0), 4.0)
    h, w = img.shape[:2]
    assert w == snapshots.WIDTH_PX and h == round(w * 0.21 * 2 / 1.5)

    def px(xm, ym):  # image pixel of a point in metres
        return (int(round((0.2 - ym) / 0.21 * (h - 1))), int(round(xm / 1.5 * (w - 1))))

    white = np.all(img[..., :3] > 245, axis=-1)
    # every particle drawn where it is (4 px squares), white far from everything
    for xm, ym in zip(x[::17], y[::17]):
        r, c = px(xm, ym)
        assert not white[r - 1:r + 2, c - 1:c + 2].all(), (xm, ym)
    assert white[px(1.3, 0.15)] and white[px(0.4, 0.15)]
    # the orange alpha = 0.5 line: the top of the VOF layer (0.06 m) right of the particles
    r, c = px(0.8, 0.06)
    patch = img[max(0, r - 6):r + 7, c, :3].astype(int)
    orange = (patch[:, 0] > 200) & (patch[:, 1] > 80) & (patch[:, 1] < 180) & (patch[:, 2] < 80)
    assert orange.any()
