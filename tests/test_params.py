import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from suspensionlab.model.params import LABELS, ParameterError, Params, load_params, make_params


def test_defaults_are_the_paper_with_labels():
    p = Params()
    assert p.ms == 290 and p.mu == 59 and p.Kt == 190000 and p.c3 == 203
    assert p.Vt == pytest.approx(135.4e-6)
    rows = {r["name"]: r for r in p.table()}
    assert rows["Vt"]["label"] == "corrected"
    assert rows["ms"]["label"] == "paper"
    assert rows["Ku"]["label"] == "assumed"
    assert rows["kappa_st"]["label"] == "calibrated"
    assert all(r["label"] in LABELS and r["unit"] for r in rows.values())


def test_derived_quantities():
    p = Params()
    assert p.W == pytest.approx(349 * 9.81)
    assert p.Xus == pytest.approx(349 * 9.81 / 190000)
    assert p.b2 == pytest.approx(1.155, rel=1e-3)  # docs/model.md section 5
    assert p.b3 == pytest.approx(8.1e3, rel=0.01)
    lo, hi = p.beta_bounds
    assert lo == pytest.approx(27.2) and hi == pytest.approx(33.3)
    assert p.replace(design_gains="printed").b3 == 1.0


@given(st.floats(max_value=0.999))
def test_tiny_or_negative_mass_rejected_naming_field_and_range(v):
    with pytest.raises(ParameterError) as e:
        make_params({"ms": v})
    assert "ms" in str(e.value) and "allowed range [1, 100000]" in str(e.value)


def test_one_path_one_message(tmp_path):
    """replace, Params(...), a dict and a TOML file: the same ParameterError and message."""
    f = tmp_path / "p.toml"
    f.write_text("ms = -1.0\n")
    msgs = []
    for build in (lambda: Params().replace(ms=-1.0), lambda: Params(ms=-1.0),
                  lambda: make_params({"ms": -1.0}), lambda: load_params(f)):
        with pytest.raises(ParameterError) as e:
            build()
        msgs.append(str(e.value))
    expected = "ms: Input should be greater than or equal to 1; allowed range [1, 100000] " \
               "(got -1.0)"
    assert msgs[:3] == [expected] * 3 and msgs[3] == f"{f}: {expected}"
    assert "pydantic" not in msgs[0] and "validation error" not in msgs[0]


@pytest.mark.parametrize("value", [True, False, "300", "1e3", b"300", None, [300.0],
                                   {"v": 300.0}])
def test_a_bool_or_a_string_is_never_a_number(value):
    with pytest.raises(ParameterError, match=r"^ms: must be a number, not .*allowed range"):
        make_params({"ms": value})
    with pytest.raises(ParameterError, match=r"^rbf_range: entry 2 must be a number"):
        make_params({"rbf_range": [0.05, value, 5.0, 1.0, 0.05, 0.05, 1.0, 0.01, 1.0]})


def test_toml_bool_and_string_refused(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("ms = true\n")
    with pytest.raises(ParameterError, match=r"p\.toml: ms: must be a number, not a bool"):
        load_params(f)
    f.write_text('Kt = "200000"\n')
    with pytest.raises(ParameterError, match=r"p\.toml: Kt: must be a number, not a string"):
        load_params(f)
    f.write_text("ms = 300\nu_max_mA = 50\n")  # a TOML integer is a number
    assert load_params(f).ms == 300.0 and load_params(f).u_max_mA == 50.0


def test_every_numeric_field_has_a_finite_range():
    """No field is unbounded: Ch = 1e300 used to pass and fail an assert in pack."""
    for row in Params.field_table():
        if isinstance(row["default"], float) or row["name"] in ("P_relief", "u_max_mA"):
            assert row["range"] and "inf" not in row["range"], row["name"]


@pytest.mark.parametrize(("field", "value"), [
    ("Ch", 1e300), ("Cv", 1e300), ("tau_v", 1e-300), ("ms", 1e-300), ("mu", 1e-300),
    ("Kt", 1e-300), ("Vt", 1e-300), ("Cd", 1e-300), ("g", 1e-300), ("Ku_min", 1e-300),
    ("rho", 1e-300), ("v_eps", 1e-300), ("P_relief", 1e300), ("u_max_mA", 1e300)])
def test_physically_absurd_values_refused_with_range(field, value):
    with pytest.raises(ParameterError, match=rf"^{field}: .*; allowed range [\[(]"):
        make_params({field: value})


@pytest.mark.parametrize("field", ["ms", "Kt", "Vt", "c1", "kappa_st", "tau_v"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected(field, bad):
    with pytest.raises(ParameterError, match=field):
        make_params({field: bad})


def test_unknown_key_and_wrong_type():
    with pytest.raises(ParameterError, match="unknown parameter"):
        make_params({"mass": 3})
    with pytest.raises(ParameterError, match="Kt"):
        make_params({"Kt": "stiff"})


def test_relations_checked():
    with pytest.raises(ParameterError, match="Ku_min"):
        make_params({"Ku_min": 4e-6})
    with pytest.raises(ParameterError, match="dead band"):
        make_params({"m2": -0.07})


def test_immutable():
    p = Params()
    with pytest.raises(ValidationError, match="frozen"):
        p.ms = 3.0  # type: ignore[misc]


def test_toml_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("ms = 300.0\nKu = 3.1e-6\n")
    assert load_params(f).ms == 300.0
    f.write_text("[params]\nmu = 40.0\n")
    assert load_params(f).mu == 40.0
    f.write_text("ms = [")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(f)
    with pytest.raises(ParameterError, match="not found"):
        load_params(tmp_path / "missing.toml")
