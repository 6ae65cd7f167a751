"""The parameter schema refuses bad profiles with a message naming key, value and range."""
import math

import pytest

from codegen.schema import FIELDS, ParamError, Params, load_params


def _data():
    return load_params("bebop1").to_dict()


def test_profiles_load_with_paper_values():
    p = load_params("bebop1")
    # SPEC §1, §2, §3: the paper's constants
    assert p.ground_effect.R == 0.05 and p.ground_effect.Kb == 0.474 and p.ground_effect.e == -0.150
    assert p.vehicle.kd_z == 0.27106224
    assert p.episode.hover_ticks == 256 and p.episode.save_ticks == 512
    assert p.learning.lambda_ == 0.1 and p.learning.alpha0 == 0.5
    b2 = load_params("bebop2")
    assert b2.vehicle.kd_z == 0.37283936
    assert math.isclose(b2.state.bin_first_centre, p.state.bin_first_centre - 0.3)


def test_every_field_is_documented():
    for f in FIELDS:
        assert f.doc, f.name
        if f.kind in (int, float):
            assert f.lo is not None and f.hi is not None, f.name


@pytest.mark.parametrize("section,key,value,words", [
    ("vehicle", "mass", float("nan"), ["vehicle.mass", "finite"]),
    ("vehicle", "mass", -1.0, ["vehicle.mass", "out of range", "0.05..20.0 kg"]),
    ("episode", "hover_ticks", 2.5, ["episode.hover_ticks", "integer"]),
    ("guidance", "variant", "fast", ["guidance.variant", "paparazzi, authors"]),
    ("guidance", "descent_speed", "0.3 km/h", ["guidance.descent_speed", "wrong unit", "m/s"]),
    ("guidance", "adapt_throttle", 1, ["guidance.adapt_throttle", "true or false"]),
])
def test_bad_values_are_named(section, key, value, words):
    d = _data()
    d[section][key] = value
    with pytest.raises(ParamError) as exc:
        Params(d, "x.toml")
    for w in words:
        assert w in str(exc.value)


def test_value_with_the_right_unit_is_accepted():
    d = _data()
    d["guidance"]["descent_speed"] = "0.3 m/s"
    assert Params(d).guidance.descent_speed == 0.3


def test_missing_and_unknown_keys():
    d = _data()
    del d["vehicle"]["kd_z"]
    with pytest.raises(ParamError, match=r"vehicle.kd_z is missing"):
        Params(d)
    d = _data()
    d["vehicle"]["kdz"] = 1.0
    with pytest.raises(ParamError, match=r"unknown key vehicle.kdz"):
        Params(d)


def test_inconsistent_heights():
    d = _data()
    d["episode"]["z_ge"] = 0.01
    with pytest.raises(ParamError, match="z_term < episode.z_ge"):
        Params(d)


def test_missing_profile_lists_the_known_ones(tmp_path):
    with pytest.raises(ParamError, match="bebop1"):
        load_params("nosuchdrone")
    bad = tmp_path / "bad.toml"
    bad.write_text("[vehicle\nmass=")
    with pytest.raises(ParamError, match="not valid TOML"):
        load_params(bad)


def test_profiles_are_read_only():
    p = load_params("bebop1")
    with pytest.raises(AttributeError):
        p.vehicle.mass = 1.0
    assert p.replace(vehicle__mass=0.5).vehicle.mass == 0.5
    assert p.vehicle.mass == 0.42
