"""Property-based bad input (hypothesis): whatever a case dict, file or --set holds, the result is
a Case or a one-line CaseError (CLI: exit 2, one stderr line, nothing written); never a crash."""
import contextlib
import copy
import io
import math
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from compare import cases
from compare.case import SCHEMA, Case, CaseError, from_dict, load, loads
from compare.cli import UsageError, _safe_name, build_parser, main, resolve_case

BASE = cases.get("slope20_h5")
BASE_TOML = BASE.to_toml()
SETTINGS = settings(deadline=None, max_examples=100, database=None,
                    suppress_health_check=[HealthCheck.too_slow])
SECTIONS = list(SCHEMA)
KEYS = [(s, k) for s in SCHEMA for k in SCHEMA[s]]

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e12, 1e13, -1e13, 1e308]),
    st.integers(),
    st.integers(min_value=-(10**500), max_value=10**500),
)
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=30), st.none(),
                    st.text(max_size=300))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=5)
names = st.one_of(st.sampled_from([k for _s, k in KEYS]), st.text(max_size=12))


@st.composite
def mutated_case(draw):
    d = copy.deepcopy(BASE.data)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["set", "set", "set", "scale", "del", "new_key",
                                     "new_section", "section_value"]))
        sec, key = draw(st.sampled_from(KEYS))
        table = d.get(sec)
        if kind in ("set", "scale", "del", "new_key") and not isinstance(table, dict):
            continue  # an earlier mutation replaced the section
        if kind == "set":
            table[key] = draw(values)
        elif kind == "scale" and isinstance(table.get(key), float):
            table[key] *= draw(st.sampled_from([-1.0, 0.0, 1e-9, 0.5, 2.0, 1e6, math.nan]))
        elif kind == "del":
            table.pop(key, None)
        elif kind == "new_key":
            table[draw(names)] = draw(values)
        elif kind == "new_section":
            d[draw(st.text(max_size=10))] = draw(values)
        elif kind == "section_value":
            d[draw(st.sampled_from(SECTIONS))] = draw(values)
    return d


def one_line(msg: str) -> bool:
    return bool(msg) and "\n" not in msg and "\r" not in msg


@SETTINGS
@given(mutated_case())
def test_from_dict_returns_a_case_or_a_case_error(d):
    try:
        c = from_dict(d)
    except CaseError as e:
        assert one_line(str(e))
        return
    assert isinstance(c, Case)
    # what validates also survives its own TOML
    assert loads(c.to_toml()).data == c.data


_DIR = Path(tempfile.mkdtemp(prefix="compare-props-"))


def _load_bytes(raw: bytes):
    p = _DIR / "case.toml"
    p.write_bytes(raw)
    return load(p)


@SETTINGS
@given(st.one_of(
    st.binary(max_size=2000),
    st.binary(min_size=1, max_size=200).map(lambda b: BASE_TOML.encode() + b"\n[" + b),
    st.binary(max_size=50).map(lambda b: b"\xff" + b),                       # never UTF-8
    st.binary(min_size=1, max_size=8).map(lambda b: b * 140_000),            # over 1 MB
    st.text(max_size=500).map(lambda t: t.encode("utf-8")),
    st.integers(1, 20000).map(lambda n: b"v = " + b"[" * n + b"]" * n),     # nesting
))
def test_load_of_junk_bytes_is_a_one_line_case_error(raw):
    try:
        _load_bytes(raw)
    except CaseError as e:
        assert one_line(str(e))
    else:
        raise AssertionError("junk loaded as a case")


def test_load_of_a_non_utf8_copy_of_a_valid_case():
    try:
        _load_bytes(BASE_TOML.replace("mud", "boue \xe9").encode("latin-1"))
    except CaseError as e:
        assert "UTF-8" in str(e) and one_line(str(e))


@SETTINGS
@given(st.text(max_size=40).flatmap(lambda base: st.sampled_from([0, 1, 2]).map(
    lambda i: BASE_TOML.replace("\n", "\n" + base, 1) if i == 0 else
    BASE_TOML.replace(" = ", " = " + base, 1) if i == 1 else base + "\n" + BASE_TOML)))
def test_loads_of_perturbed_valid_text(text):
    try:
        c = loads(text)
    except CaseError as e:
        assert one_line(str(e))
    else:
        assert isinstance(c, Case)


set_values = st.one_of(
    st.text(max_size=30),
    numbers.map(repr),
    st.sampled_from(["nan", "inf", "-inf", "1e400", "true", "[1,2]", '"x"', "{a=1}", "",
                     "../x", "..", "9" * 5000, "[" * 3000, "0x10", "1_000", "1e-5"]),
)
set_items = st.one_of(
    st.text(max_size=60),
    st.tuples(st.one_of(st.sampled_from([f"{s}.{k}" for s, k in KEYS]), st.text(max_size=15)),
              set_values).map(lambda kv: f"{kv[0]}={kv[1]}"),
)


def _refusal(argv):
    """The reason main(argv) must refuse, or None if it would go on to run."""
    try:
        args = build_parser().parse_args(argv)
        case = resolve_case(args)
        _safe_name(case.name)
    except (CaseError, UsageError) as e:
        return e
    return None


@SETTINGS
@given(st.lists(set_items, min_size=1, max_size=3))
def test_set_is_refused_cleanly_or_resolves(items):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        argv = ["run"]
        for s in items:
            argv += ["--set", s]
        argv += ["--out", str(out)]
        if _refusal(argv) is None:
            return  # valid: would run the solver, which these tests never do
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()) as o:
            rc = main(argv)
        assert rc == 2
        msg = err.getvalue()
        assert msg.count("\n") == 1 and msg.startswith("compare: error: "), msg
        assert o.getvalue() == ""
        assert not out.exists() and list(Path(tmp).iterdir()) == []
