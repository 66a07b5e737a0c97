"""The case spec (compare.case): schema, validation, loading, overrides, TOML round trip."""
import copy
import math

import pytest

from compare import cases
from compare.case import (PHYSICAL_SECTIONS, REQUIRED, SCHEMA, Case, CaseError, from_dict, load,
                          loads, parse_override)

FLUME = cases.get("slope20_h5")


def flume_dict():
    return copy.deepcopy(FLUME.data)


def refused(data_or_text, *words):
    """The CaseError message of a bad case: one line, naming what is wrong."""
    with pytest.raises(CaseError) as ei:
        if isinstance(data_or_text, str):
            loads(data_or_text)
        else:
            from_dict(data_or_text)
    msg = str(ei.value)
    assert msg and "\n" not in msg
    for w in words:
        assert w in msg, msg
    return msg


def with_(**dotted):
    return {k.replace("__", "."): v for k, v in dotted.items()}


def override(**dotted):
    return FLUME.with_overrides(with_(**dotted))


# ----------------------------------------------------------------- the bad inputs of issue 2
def test_malformed_toml():
    refused("[flume\nlength = 3.0\n", "malformed TOML")
    refused(FLUME.to_toml().replace("length = 3.0", "length = = 3.0"), "malformed TOML")


def test_unknown_key_and_section():
    d = flume_dict()
    d["flume"]["lenght"] = 3.0
    refused(d, "unknown key flume.lenght")
    d = flume_dict()
    d["flumes"] = {}
    refused(d, "unknown section [flumes]")
    with pytest.raises(CaseError, match="unknown key"):
        FLUME.with_overrides({"fluid.yeld_stress": 50.0})
    with pytest.raises(CaseError, match="unknown key"):
        FLUME.with_overrides({"yield_stress": 50.0})


@pytest.mark.parametrize("section, key", [(s, k) for s, keys in SCHEMA.items()
                                          for k, (_t, d, _h) in keys.items() if d is REQUIRED])
def test_missing_required_value(section, key):
    d = flume_dict()
    del d[section][key]
    refused(d, f"missing required value {section}.{key}")


def test_missing_required_section():
    d = flume_dict()
    del d["fluid"]
    refused(d, "missing required value fluid.")


@pytest.mark.parametrize("key", ["flume.length", "flume.height", "reservoir.length",
                                 "reservoir.depth", "sph.dx", "foam.dx", "obstacle.thickness",
                                 "obstacle.window_width", "sensors.band_width", "run.t_end"])
@pytest.mark.parametrize("value", [0.0, -0.1])
def test_non_positive_length(key, value):
    with pytest.raises(CaseError, match=f"{key} must be positive"):
        FLUME.with_overrides({key: value})


@pytest.mark.parametrize("x", [3.5, 2.995, 3.0])
def test_obstacle_outside_the_flume(x):
    with pytest.raises(CaseError, match="outside the flume"):
        override(obstacle__x=x)


def test_obstacle_negative_position():
    with pytest.raises(CaseError, match="obstacle.x must not be negative"):
        override(obstacle__x=-1.0)


@pytest.mark.parametrize("x", [0.1, 0.45, 0.455])
def test_obstacle_on_the_reservoir(x):
    # x = 0.455: the face is past the reservoir but the 12 mm window is not
    with pytest.raises(CaseError, match="sits on the reservoir"):
        override(obstacle__x=x)


def test_obstacle_just_past_the_reservoir_window_is_allowed():
    assert override(obstacle__x=0.45 + 0.012 + 1e-6).has_obstacle


def test_obstacle_reaching_the_top():
    with pytest.raises(CaseError, match="reaches the flume top"):
        override(obstacle__height=0.4)


def test_reservoir_longer_than_the_flume():
    with pytest.raises(CaseError, match="longer than the flume"):
        override(reservoir__length=3.5)
    with pytest.raises(CaseError, match="exceeds the flume height"):
        override(reservoir__depth=0.5)


@pytest.mark.parametrize("name", ["bingam", "Bingham", "", "casson"])
def test_unknown_rheology(name):
    with pytest.raises(CaseError, match="unknown fluid.rheology"):
        override(fluid__rheology=name)


@pytest.mark.parametrize("key, value, line", [
    ("viscous_scheme", "semi",
     "sph.viscous_scheme must be auto, explicit or implicit, got 'semi'"),
    ("ghost_velocity", "slip", "sph.ghost_velocity must be split or no_slip, got 'slip'"),
    ("viscous_operator", "morris",
     "sph.viscous_operator must be stress or laplacian, got 'morris'"),
])
def test_unknown_sph_method(key, value, line):
    data = flume_dict()
    data["sph"][key] = value
    assert refused(data) == line


def test_dx_larger_than_the_obstacle():
    with pytest.raises(CaseError, match="larger than the obstacle height"):
        cases.get("slope20_h1", {"sph.dx": 0.012})
    with pytest.raises(CaseError, match="larger than the obstacle height"):
        cases.get("slope10_h2", {"sph.dx": 0.021})


def test_one_cm_obstacle_at_6_mm_is_allowed():
    c = cases.get("slope20_h1")
    assert c.obstacle.height == 0.01 and c.sph.dx == 0.006 and c.has_obstacle
    assert cases.get("slope20_h1", {"sph.dx": 0.01}).sph.dx == 0.01  # dx = height: allowed


def test_no_obstacle_any_dx_within_the_reservoir():
    assert cases.get("slope20_h0", {"sph.dx": 0.05}).sph.dx == 0.05


# ----------------------------------------------------------------- types and hostile values
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e13, 10**400, "3", True,
                                   [3.0], {"v": 3.0}, None])
def test_non_numbers_and_non_finite_numbers(value):
    d = flume_dict()
    d["flume"]["length"] = value
    refused(d, "flume.length")


@pytest.mark.parametrize("key, value", [("flume.outflow", 1), ("flume.outflow", "yes"),
                                        ("sph.smoothing_interval", 20.5),
                                        ("sph.smoothing_interval", True),
                                        ("sph.smoothing_interval", 10**10),
                                        ("case.name", 5), ("case.name", "x" * 201),
                                        ("sensors.x", 1.2), ("sensors.x", [1.2, "a"]),
                                        ("sensors.x", [0.5] * 101), ("flume.body_force", [1.0])])
def test_wrong_types(key, value):
    with pytest.raises(CaseError, match=key.replace(".", r"\.")):
        FLUME.with_overrides({key: value})


def test_integers_are_accepted_as_floats():
    c = loads(FLUME.to_toml().replace("length = 3.0", "length = 3"))
    assert c.flume.length == 3.0 and isinstance(c.flume.length, float)


def test_a_section_that_is_not_a_table():
    d = flume_dict()
    d["flume"] = 3.0
    refused(d, "[flume] must be a table")
    refused("flume = 3.0\n", "[flume] must be a table")
    refused([1, 2], "table")


def test_deeply_nested_toml_is_refused_cleanly():
    refused("v = " + "[" * 5000 + "]" * 5000, "malformed TOML")


def test_newline_in_a_quoted_key_stays_one_line():
    refused(FLUME.to_toml() + '\n["a\\nb"]\nx = 1\n', "unknown section")


# ----------------------------------------------------------------- files
def test_load_file(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(FLUME.to_toml(), encoding="utf-8")
    assert load(p).data == FLUME.data
    assert load(p, {"fluid.yield_stress": 50.0}).fluid.yield_stress == 50.0


def test_load_missing_file_non_utf8_and_huge(tmp_path):
    with pytest.raises(CaseError, match="cannot read case file"):
        load(tmp_path / "nope.toml")
    with pytest.raises(CaseError, match="cannot read case file"):
        load(tmp_path)  # a folder
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(FLUME.to_toml().replace("mud", "boue é").encode("latin-1"))
    with pytest.raises(CaseError, match="not UTF-8"):
        load(bad)
    big = tmp_path / "big.toml"
    big.write_text(FLUME.to_toml() + "#" * 1_000_001, encoding="utf-8")
    with pytest.raises(CaseError, match="larger than 1 MB"):
        load(big)


def test_the_file_is_data_not_code(tmp_path):
    p = tmp_path / "evil.toml"
    marker = tmp_path / "pwned"
    p.write_text(FLUME.to_toml().replace(
        'name = "slope20_h5"', f'name = "__import__(\'os\').system(\'touch {marker}\')"'))
    c = load(p)
    assert c.name.startswith("__import__") and not marker.exists()


# ----------------------------------------------------------------- overrides
@pytest.mark.parametrize("item, expected", [
    ("fluid.yield_stress=50", ("fluid.yield_stress", 50)),
    ("fluid.yield_stress = 50.5", ("fluid.yield_stress", 50.5)),
    ("fluid.rheology=herschel_bulkley", ("fluid.rheology", "herschel_bulkley")),
    ('fluid.rheology="bingham"', ("fluid.rheology", "bingham")),
    ("flume.outflow=false", ("flume.outflow", False)),
    ("sensors.x=[1.0, 2.0]", ("sensors.x", [1.0, 2.0])),
    ("case.description=a=b", ("case.description", "a=b")),
    ("fluid.density=nan", ("fluid.density", None)),
])
def test_parse_override(item, expected):
    key, value = parse_override(item)
    assert key == expected[0]
    if expected[1] is None:
        assert math.isnan(value)
    else:
        assert value == expected[1] and type(value) is type(expected[1])


def test_parse_override_needs_key_value():
    with pytest.raises(CaseError, match="key=value"):
        parse_override("fluid.yield_stress")


def test_overrides_do_not_touch_the_original():
    before = copy.deepcopy(FLUME.data)
    c = FLUME.with_overrides({"fluid.yield_stress": 50.0})
    assert c.fluid.yield_stress == 50.0 and FLUME.data == before


def test_overrides_are_validated():
    with pytest.raises(CaseError, match="must not be negative"):
        FLUME.with_overrides({"fluid.yield_stress": -1.0})


# ----------------------------------------------------------------- the named cases
def test_seventeen_named_cases_load():
    names = cases.names()
    assert len(names) == len(set(names)) == 17
    expected = {f"slope{s}_h{h}" for s in (10, 20) for h in range(6)}
    assert expected | {"dambreak_water", "hydrostatic", "poiseuille_bingham",
                       "film_bingham", "current_newtonian"} == set(names)
    for n in names:
        c = cases.get(n)
        assert isinstance(c, Case) and c.name == n and c.data["case"]["description"]


def test_unknown_named_case():
    for n in ("slope30_h5", "slope20_h6", "../slope20_h5", "slope20_h5/../x", ""):
        with pytest.raises(CaseError, match="unknown case"):
            cases.get(n)


def test_flume_family_defaults():
    c = cases.get("slope10_h3")
    assert c.flume.slope_percent == 10.0 and c.obstacle.height == pytest.approx(0.03)
    assert (c.reservoir.length, c.reservoir.depth) == (0.45, 0.3)
    assert (c.fluid.yield_stress, c.fluid.consistency, c.fluid.viscosity_max) == (35, 20, 1000)
    assert c.fluid.density == 2000.0 and c.sensors.x == [1.2, 1.5, 1.8]
    h0 = cases.get("slope20_h0")
    assert not h0.has_obstacle and h0.window_height == 0.05 and h0.obstacle.enabled


def test_gravity_is_rotated_by_the_slope():
    gx, gy = cases.get("slope20_h5").gravity_vector
    theta = math.atan(0.2)
    assert gx == pytest.approx(9.81 * math.sin(theta)) and gy == pytest.approx(
        -9.81 * math.cos(theta))
    assert math.hypot(gx, gy) == pytest.approx(9.81)
    assert cases.get("poiseuille_bingham").gravity_vector == (1.0, 0.0)


@pytest.mark.parametrize("name", cases.names())
def test_toml_round_trip(name):
    c = cases.get(name)
    back = loads(c.to_toml())
    assert back.data == c.data
    assert back.hash() == c.hash() and back.hash(tuple(SCHEMA)) == c.hash(tuple(SCHEMA))


def test_round_trip_of_awkward_strings():
    c = FLUME.with_overrides({"case.description": 'mud "quoted" \\ tab\t DEL\x7f emoji \U0001F600'})
    assert loads(c.to_toml()).data == c.data


def test_hash_covers_physics_not_numerics():
    assert FLUME.hash() == FLUME.with_overrides({"sph.dx": 0.005}).hash()
    assert FLUME.hash() != FLUME.with_overrides({"fluid.yield_stress": 50.0}).hash()
    assert set(PHYSICAL_SECTIONS) <= set(SCHEMA)


def test_case_defaults_of_the_sph_numerics_are_the_solvers():
    """The [sph] defaults of a case file and those of ``sph.scene.Numerics`` (the solver's, for
    scenes built without a case) are written in two places: they must not drift apart."""
    import dataclasses

    from sph.scene import Numerics

    solver = {f.name: f.default for f in dataclasses.fields(Numerics)
              if f.default is not dataclasses.MISSING}
    shared = set(solver) & set(SCHEMA["sph"])
    assert len(shared) >= 12  # every numerical parameter but dx and threads
    for key in sorted(shared):
        assert SCHEMA["sph"][key][1] == solver[key], key
