"""The command line (compare.cli): bad input gives one line on stderr, exit 2, nothing written;
`compare cases`; --set, --dx; case names that are paths. Nothing here runs a solver."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from compare import cases
from compare.case import SCHEMA, loads
from compare.cli import build_parser, main, resolve_case

FLUME_TOML = cases.get("slope20_h5").to_toml()


def resolve(*argv):
    return resolve_case(build_parser().parse_args(["run", *argv]))


def files_under(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def assert_refused(capsys, argv, root: Path, *words):
    """main(argv) gives exit 2, one stderr line naming the problem, no stdout, nothing new
    under ``root`` (which holds the inputs)."""
    before = files_under(root)
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith("compare: error: ") and "Traceback" not in err
    for w in words:
        assert w in err, err
    assert files_under(root) == before
    return err


@pytest.fixture
def out(tmp_path):
    return tmp_path / "out"


BAD_SETS = [
    # (case, --set items, words in the message)
    ("slope20_h5", ["flume.lenght=3"], ["unknown key"]),
    ("slope20_h5", ["flumes.length=3"], ["unknown key"]),
    ("slope20_h5", ["flume.length=0"], ["flume.length must be positive"]),
    ("slope20_h5", ["flume.length=-3"], ["flume.length must be positive"]),
    ("slope20_h5", ["reservoir.depth=0"], ["reservoir.depth must be positive"]),
    ("slope20_h5", ["obstacle.thickness=-0.01"], ["obstacle.thickness must be positive"]),
    ("slope20_h5", ["obstacle.x=3.5"], ["outside the flume"]),
    ("slope20_h5", ["obstacle.x=2.995"], ["outside the flume"]),
    ("slope20_h5", ["obstacle.x=0.2"], ["on the reservoir"]),
    ("slope20_h5", ["reservoir.length=3.5"], ["longer than the flume"]),
    ("slope20_h5", ["fluid.rheology=bingam"], ["unknown fluid.rheology"]),
    ("slope20_h5", ["fluid.rheology=casson"], ["unknown fluid.rheology"]),
    ("slope20_h1", ["sph.dx=0.012"], ["larger than the obstacle height"]),
    ("slope20_h5", ["fluid.density=nan"], ["fluid.density"]),
    ("slope20_h5", ["fluid.density=inf"], ["fluid.density"]),
    ("slope20_h5", ["fluid.density=1e400"], ["fluid.density"]),
    ("slope20_h5", ["fluid.density=heavy"], ["fluid.density must be a number"]),
    ("slope20_h5", ["fluid.density=[1, 2]"], ["fluid.density must be a number"]),
    ("slope20_h5", ["fluid.density=" + "9" * 5000], ["fluid.density"]),
    ("slope20_h5", ["sph.smoothing_interval=2.5"], ["must be an integer"]),
    ("slope20_h5", ["flume.outflow=1"], ["true or false"]),
    ("slope20_h5", ["fluid.yield_stress"], ["key=value"]),
    ("slope20_h5", ["case.name=../escape"], ["cannot be used as a folder name"]),
    ("slope20_h5", ["case.name=.."], ["cannot be used as a folder name"]),
    ("slope20_h5", ["case.name=a\\b"], ["cannot be used as a folder name"]),
    ("slope20_h5", ["case.name="], ["cannot be used as a folder name"]),
]


@pytest.mark.parametrize("case, sets, words", BAD_SETS)
def test_bad_set(capsys, tmp_path, out, case, sets, words):
    argv = ["run", "--case", case, "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    assert_refused(capsys, argv, tmp_path, *words)
    assert not out.exists()


@pytest.mark.parametrize("argv, words", [
    (["--case", "slope20_h1", "--dx", "0.012"], ["sph.dx", "larger than the obstacle height"]),
    (["--dx", "0"], ["sph.dx must be positive"]),
    (["--dx", "-0.006"], ["must be positive"]),
    (["--dx", "nan"], ["sph.dx"]),
    (["--dx", "inf"], ["sph.dx"]),
    (["--dx", "abc"], ["--dx", "invalid float"]),
    (["--t-end", "-1"], ["run.t_end must be positive"]),
    (["--t-end", "1e9"], ["unreasonably long"]),
    (["--np", "0"], ["foam.ranks must be at least 1"]),
    (["--np", "two"], ["--np"]),
    (["--code", "fortran"], ["--code"]),
    (["--case", "slope30_h5"], ["unknown case"]),
    (["--case", "../slope20_h5"], ["unknown case"]),
    (["--case", "../../etc/passwd"], ["unknown case"]),
    (["--case", "slope20_h5", "--case-file", "x.toml"], ["not allowed with"]),
    (["--bogus"], ["unrecognized arguments"]),
    (["--set"], ["--set", "expected one argument"]),
])
def test_bad_options(capsys, tmp_path, out, argv, words):
    assert_refused(capsys, ["run", *argv, "--out", str(out)], tmp_path, *words)
    assert not out.exists()


def test_bad_command(capsys, tmp_path):
    assert_refused(capsys, ["frobnicate"], tmp_path, "invalid choice")
    assert_refused(capsys, ["cases", "--show", "nope"], tmp_path, "unknown case")
    assert_refused(capsys, ["cases", "--show", "../flume"], tmp_path, "unknown case")


def _case_file(tmp_path, text=None, data=None, name="case.toml"):
    d = tmp_path / "input"
    d.mkdir(exist_ok=True)
    p = d / name
    if data is not None:
        p.write_bytes(data)
    else:
        p.write_text(text, encoding="utf-8")
    return p


BAD_FILES = {
    "malformed": (FLUME_TOML.replace("[fluid]", "[fluid"), ["malformed TOML"]),
    "unknown_key": (FLUME_TOML.replace("[fluid]", "[fluid]\ncolour = 3"),
                    ["unknown key fluid.colour"]),
    "missing": ("\n".join(l for l in FLUME_TOML.splitlines() if not l.startswith("density =")),
                ["missing required value fluid.density"]),
    "missing_section": (FLUME_TOML.split("[reservoir]")[0], ["missing required value"]),
    "non_positive": (FLUME_TOML.replace("length = 3.0", "length = -3.0"), ["flume.length"]),
    "obstacle_outside": (FLUME_TOML.replace("\nx = 1.0", "\nx = 4.0"), ["outside the flume"]),
    "obstacle_on_reservoir": (FLUME_TOML.replace("\nx = 1.0", "\nx = 0.3"), ["on the reservoir"]),
    "reservoir_longer": (FLUME_TOML.replace("length = 0.45", "length = 3.2"),
                         ["longer than the flume"]),
    "unknown_rheology": (FLUME_TOML.replace('"bingham"', '"mayonnaise"'),
                         ["unknown fluid.rheology"]),
    "dx_too_coarse": (FLUME_TOML.replace("dx = 0.006", "dx = 0.06"), ["larger than the obstacle"]),
    "name_escapes": (FLUME_TOML.replace('name = "slope20_h5"', 'name = "../../escape"'),
                     ["cannot be used as a folder name"]),
    "empty": ("", ["missing required value"]),
    "not_a_table": ("flume = 3\n", ["must be a table"]),
    "nested": ("v = " + "[" * 3000 + "]" * 3000, ["malformed TOML"]),
    "huge_int": (FLUME_TOML.replace("length = 3.0", "length = " + "1" * 400), ["flume.length"]),
    "too_many_digits": (FLUME_TOML.replace("length = 3.0", "length = " + "1" * 5000),
                        ["malformed TOML"]),
}


@pytest.mark.parametrize("which", sorted(BAD_FILES))
def test_bad_case_file(capsys, tmp_path, which):
    text, words = BAD_FILES[which]
    p = _case_file(tmp_path, text)
    out = tmp_path / "a" / "out"
    assert_refused(capsys, ["run", "--case-file", str(p), "--out", str(out)], tmp_path, *words)
    assert not (tmp_path / "a").exists()


def test_hostile_case_files(capsys, tmp_path):
    out = tmp_path / "out"
    p = _case_file(tmp_path, data=b"\xff\xfe\x00[flume]\x80", name="binary.toml")
    assert_refused(capsys, ["run", "--case-file", str(p), "--out", str(out)], tmp_path, "UTF-8")
    p = _case_file(tmp_path, FLUME_TOML + "# pad\n" * 200_000, name="long.toml")
    assert_refused(capsys, ["run", "--case-file", str(p), "--out", str(out)], tmp_path, "1 MB")
    assert_refused(capsys, ["run", "--case-file", str(tmp_path / "none.toml"), "--out", str(out)],
                   tmp_path, "cannot read case file")
    assert_refused(capsys, ["run", "--case-file", str(tmp_path / "input"), "--out", str(out)],
                   tmp_path, "cannot read case file")
    assert not out.exists()


def test_out_that_cannot_be_a_folder(capsys, tmp_path):
    f = tmp_path / "file"
    f.write_text("keep me")
    assert_refused(capsys, ["run", "--out", str(f)], tmp_path, "not a folder")
    assert_refused(capsys, ["run", "--out", str(f / "sub")], tmp_path, "not a folder")
    assert_refused(capsys, ["run", "--out", str(tmp_path / ("x" * 300))], tmp_path,
                   "cannot be used")
    assert f.read_text() == "keep me"


def test_existing_result_is_not_replaced(capsys, tmp_path):
    out = tmp_path / "out"
    (out / "slope20_h5" / "sph").mkdir(parents=True)
    (out / "slope20_h5" / "sph" / "run.json").write_text("{}")
    assert_refused(capsys, ["run", "--out", str(out)], tmp_path, "already holds a result")
    assert (out / "slope20_h5" / "sph" / "run.json").read_text() == "{}"


def test_subprocess_exit_status_and_single_stderr_line(tmp_path):
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "compare", "run", "--case", "slope20_h5",
                        "--set", "reservoir.length=3.5", "--out", str(out)],
                       capture_output=True, text=True, timeout=120,
                       env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("compare: error: ")
    assert "longer than the flume" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists()


# ----------------------------------------------------------------- compare cases
def test_cases_lists_all_seventeen_with_descriptions(capsys):
    assert main(["cases"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 17
    listed = {}
    for line in lines:
        name, _, desc = line.partition(" ")
        listed[name] = desc.strip()
    assert set(listed) == set(cases.names())
    for name, desc in listed.items():
        assert desc == cases.get(name).data["case"]["description"] and desc


@pytest.mark.parametrize("name", ["slope20_h5", "slope10_h0", "dambreak_water",
                                  "poiseuille_bingham"])
def test_show_round_trips(capsys, name):
    assert main(["cases", "--show", name]) == 0
    text = capsys.readouterr().out
    back = loads(text)
    case = cases.get(name)
    assert back.data == case.data
    assert back.hash() == case.hash() and back.hash(tuple(SCHEMA)) == case.hash(tuple(SCHEMA))
    assert f'name = "{name}"' in text


# ----------------------------------------------------------------- options that resolve
def test_set_changes_the_case():
    c = resolve("--set", "fluid.yield_stress=50")
    assert c.fluid.yield_stress == 50.0 and c.hash() != cases.get("slope20_h5").hash()
    c = resolve("--set", "fluid.yield_stress=50", "--set", "fluid.consistency=10.5")
    assert (c.fluid.yield_stress, c.fluid.consistency) == (50.0, 10.5)
    assert resolve("--set", "fluid.rheology=herschel_bulkley", "--set",
                   "fluid.index=0.333").fluid.rheology == "herschel_bulkley"


def test_dx_sets_both_codes():
    c = resolve("--dx", "0.004")
    assert c.sph.dx == 0.004 and c.foam.dx == 0.004
    c = resolve("--dx", "0.004", "--set", "foam.dx=0.008")
    assert (c.sph.dx, c.foam.dx) == (0.004, 0.008)
    c = resolve("--set", "sph.dx=0.005")
    assert (c.sph.dx, c.foam.dx) == (0.005, cases.get("slope20_h5").foam.dx)


def test_t_end_np_and_default_case():
    c = resolve("--t-end", "0.5", "--np", "2")
    assert c.name == "slope20_h5" and c.run.t_end == 0.5 and c.foam.ranks == 2


def test_one_cm_obstacle_at_6_mm_resolves():
    c = resolve("--case", "slope20_h1", "--dx", "0.006")
    assert c.has_obstacle and c.obstacle.height == 0.01


def test_case_file_with_overrides(tmp_path):
    p = _case_file(tmp_path, FLUME_TOML)
    c = resolve("--case-file", str(p), "--set", "fluid.yield_stress=50", "--dx", "0.01")
    assert c.fluid.yield_stress == 50.0 and c.sph.dx == 0.01 and c.name == "slope20_h5"
