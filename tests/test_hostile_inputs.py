"""Hostile parameter files and road tables (issue 8, items 12, 18, 20, 21, 22).

Each input is either refused with one ParameterError/ValueError line that names the culprit
(the field, the file, the row) and is capped in length, or gives a Params / Road that is
correct. Never a traceback of another type, a hang, or a silent coercion.
"""

import json
import math

import numpy as np
import pytest
from hypothesis import event, given
from hypothesis import strategies as st
from typer.testing import CliRunner

from suspensionlab.model.params import (
    MAX_FILE_BYTES,
    ParameterError,
    Params,
    allowed_range,
    load_params,
    make_params,
)
from suspensionlab.road import from_csv
from suspensionlab.road.profile import _is_number

FIELDS = list(Params.model_fields)
NUMERIC = [n for n, f in Params.model_fields.items()
           if isinstance(f.default, float) or n in ("P_relief", "u_max_mA")]
RELATIONS = ("Ku_min", "Ku_max", "ST_C", "ST_E", "m2", "m3")
CAP = 1000  # every message is shorter than this


def assert_one_line(msg: str, *names: str) -> None:
    assert "\n" not in msg and "\r" not in msg, msg[:300]
    assert 0 < len(msg) < CAP, len(msg)
    assert "Traceback" not in msg and "pydantic" not in msg
    for name in names:
        assert name in msg, (name, msg)


def bounds(name: str) -> tuple[float, float]:
    """The closed ends of a field's range (an open end nudged inside)."""
    f = Params.model_fields[name]
    lo = hi = None
    for m in f.metadata:
        if getattr(m, "ge", None) is not None:
            lo = float(m.ge)
        if getattr(m, "gt", None) is not None:
            lo = 1e-300 if m.gt == 0 else m.gt * (1 + 1e-12)
        if getattr(m, "le", None) is not None:
            hi = float(m.le)
        if getattr(m, "lt", None) is not None:
            hi = -1e-300 if m.lt == 0 else m.lt * (1 - 1e-12)
    return lo, hi


# --- parameters: explicit cases ---------------------------------------------------------------

def test_700000_unknown_keys_listed_capped():
    with pytest.raises(ParameterError) as e:
        make_params({f"k{i}": 1.0 for i in range(700_000)})
    assert_one_line(str(e.value), "unknown parameters 'k0', 'k1', 'k2', 'k3' and 699996 more")


def test_many_unknown_keys_in_a_file(tmp_path):
    f = tmp_path / "keys.toml"
    f.write_text("".join(f"key{i} = {i}\n" for i in range(50_000)))
    with pytest.raises(ParameterError) as e:
        load_params(f)
    assert_one_line(str(e.value), str(f), "and 49996 more")


def test_unknown_key_suggests_the_name():
    with pytest.raises(ParameterError, match=r"unknown parameter 'Ms' \(did you mean 'ms'\?\)"):
        make_params({"Ms": 300.0})


def test_huge_string_value_is_not_echoed_whole(tmp_path):
    for value in ("x" * 10_000_000, "[/b] [red]" * 100_000, "a\nb\r\n" * 1000):
        with pytest.raises(ParameterError) as e:
            make_params({"ms": value, "design_gains": value})
        assert_one_line(str(e.value), "ms: must be a number, not a string",
                        "design_gains: Input should be 'nominal' or 'printed'")
    f = tmp_path / "big.toml"
    f.write_text('ms = "' + "x" * (MAX_FILE_BYTES + 10) + '"\n')
    with pytest.raises(ParameterError) as e:
        load_params(f)
    assert_one_line(str(e.value), str(f), f"larger than {MAX_FILE_BYTES} bytes")
    f.write_text('ms = "' + "x" * 3_000_000 + '"\n')  # under the size limit: parsed, cut
    with pytest.raises(ParameterError) as e:
        load_params(f)
    assert_one_line(str(e.value), str(f), "ms: must be a number, not a string")


def test_huge_key_and_markup_key_are_cut_and_literal():
    with pytest.raises(ParameterError) as e:
        make_params({"k" * 1_000_000: 1.0, "[/b]\n": 2.0})
    assert_one_line(str(e.value), "unknown parameters", "'[/b]\\n'")


def test_many_bad_fields_listed_capped():
    with pytest.raises(ParameterError) as e:
        make_params({name: True for name in NUMERIC})
    msg = str(e.value)
    assert_one_line(msg, "ms: must be a number, not a bool", f"and {len(NUMERIC) - 4} more")
    assert msg.count("must be a number") == 4


@pytest.mark.parametrize(("content", "match"), [
    (bytes(range(256)) * 4, r"not UTF-8 text \(byte 0x80 on line 2\)"),
    ("ms = 300.0\n".encode("utf-16"), "is UTF-16 text; save it as UTF-8"),
    (b"ms = 300.0\n# caf\xe9\n", r"not UTF-8 text \(byte 0xe9 on line 2\)"),
    (b"\x00\x00\x00", "not valid TOML"),
    (b"ms = [", "not valid TOML"),
    (b"ms = " + b"[" * 3000 + b"1.0" + b"]" * 3000, "nested too deeply"),
    (b"ms = " + b"{a = " * 3000 + b"1" + b"}" * 3000, "nested too deeply"),
    (b"[" + b".".join([b"a"] * 3000) + b"]\nx = 1\n", "unknown parameter 'a'"),
    (b"[" + b".".join([b"params"] + [b"ms"] * 3000) + b"]\nx = 1\n",
     "ms: must be a number, not a dict"),
    (b"params = 3\n", "params must be a table"),
    (b"ms = 300.0\n[params]\nmu = 50.0\n", r"put every key under \[params\] or none"),
    (b"ms = 1979-05-27\n", "ms: must be a number, not a date"),
    (b"ms = 1e400\n", "ms: Input should be a finite number"),
    (b"ms = nan\n", "ms: Input should be a finite number"),
    (b"ms = 123456789012345678901234567890\n", "not valid TOML|ms: .*allowed range"),
    (b"rbf_centers = [[0.0]]\n", "rbf_centers: must be 5 rows"),
    (b"rbf_widths = [" + b"1.0, " * 100_000 + b"]\n", r"rbf_widths: must be a list of 9 numbers"
                                                      r" \(got 100000 entries\)"),
])
def test_bad_parameter_files(tmp_path, content, match):
    f = tmp_path / "hostile.toml"
    f.write_bytes(content)
    with pytest.raises(ParameterError, match=match) as e:
        load_params(f)
    assert_one_line(str(e.value), str(f))


def test_parameter_file_kinds(tmp_path):
    with pytest.raises(ParameterError, match="is a folder, not a parameter file"):
        load_params(tmp_path)
    with pytest.raises(ParameterError, match="parameter file not found"):
        load_params(tmp_path / "missing.toml")
    with pytest.raises(ParameterError, match="must be a path"):
        load_params(123)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="must be a dict"):
        make_params([("ms", 300.0)])  # type: ignore[arg-type]
    f = tmp_path / "bom.toml"
    f.write_bytes("ms = 300.0\n".encode("utf-8-sig"))  # a byte-order mark is accepted
    assert load_params(f).ms == 300.0
    f.write_bytes(b"")
    assert load_params(f) == Params()


def test_pack_refuses_a_non_finite_derived_quantity():
    """A bypassed validation (model_construct) is refused by name, not by an assert."""
    from suspensionlab.model.layout import pack

    prm = Params.model_construct(**{**Params().model_dump(), "Ch": 1e300, "Vt": 1e-300})
    with pytest.raises(ParameterError, match=r"derived quantity b3 = inf is not finite.*Ch"):
        pack(prm)


@pytest.mark.parametrize("name", NUMERIC)
def test_every_field_at_both_ends_gives_a_finite_loop(name):
    """Tiny masses used to reach the eigenvalue solver as NaN ("Array must not contain infs
    or NaNs"); within the bounds, the parameter vector and the linearised loop are finite."""
    from suspensionlab.model.layout import pack
    from suspensionlab.sim.analysis import closed_loop_eigenvalues

    for v in bounds(name):
        if name == "Ct" and v == 0:
            continue  # simulate refuses Ct = 0 for a controller (the landing tire divides)
        try:
            prm = Params().replace(**{name: v})
        except ParameterError as exc:
            assert any(r in str(exc) for r in RELATIONS)  # only a relation may refuse it
            continue
        assert np.all(np.isfinite(pack(prm)))
        for system in ("passive", "nac"):
            with np.errstate(over="raise", invalid="raise", divide="raise"):
                assert np.all(np.isfinite(closed_loop_eigenvalues(system, prm))), (name, v)


def test_cli_params_refuses_hostile_files_in_one_line(tmp_path):
    from suspensionlab.apps.cli import app

    runner = CliRunner()
    binary = tmp_path / "binary.toml"
    binary.write_bytes(bytes(range(256)))
    deep = tmp_path / "deep.toml"
    deep.write_text("ms = " + "[" * 3000 + "1.0" + "]" * 3000)
    flag = tmp_path / "flag.toml"
    flag.write_text("ms = true\n")
    for path, word in ((binary, "binary.toml"), (deep, "deep.toml"), (flag, "flag.toml"),
                       (tmp_path, "is a folder")):
        r = runner.invoke(app, ["params", "--params", str(path)], env={"COLUMNS": "500"})
        assert r.exit_code == 2, r.output
        assert "Traceback" not in r.output and isinstance(r.exception, SystemExit)
        assert word in " ".join(r.output.split())


# --- parameters: generated TOML files ----------------------------------------------------------

def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else
                                            "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_key(k: str) -> str:
    return json.dumps(k, ensure_ascii=False).replace("\x7f", "\\u007f")


def in_range(name: str):
    lo, hi = bounds(name)
    return st.floats(lo, hi, allow_nan=False)


scalars = st.one_of(
    st.booleans(), st.integers(-2**63, 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-300, 1e300, 5e-324, -0.0, 1e308, 0.0, 1.0]),
    st.text(max_size=12),
    st.sampled_from(["300", "1e3", "nan", " 290 ", "true", "nominal", "printed", "[/b]"]),
    st.just("z" * 100_000))
values = st.recursive(scalars, lambda ch: st.lists(ch, max_size=4)
                      | st.dictionaries(st.text(max_size=5), ch, max_size=3), max_leaves=8)
keys = st.one_of(st.sampled_from(FIELDS), st.text(min_size=1, max_size=12))
good = st.sampled_from(NUMERIC).flatmap(lambda n: st.tuples(st.just(n), in_range(n)))
entries = st.one_of(st.tuples(keys, values), good, good)


@given(st.lists(entries, max_size=6), st.booleans(), st.integers(0, 3000))
def test_generated_parameter_files(tmp_path_factory, items, under_params, depth):
    doc = dict(items)
    text = "\n".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items()) + "\n"
    if depth > 1000:  # an array nested deeper than a parser's recursion
        doc.pop("ms", None)
        text = "\n".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items())
        text += "\nms = " + "[" * depth + "1.0" + "]" * depth + "\n"
        doc["ms"] = None  # the culprit
    if under_params:
        text = "[params]\n" + text
    f = tmp_path_factory.mktemp("gen") / "p.toml"
    f.write_text(text, encoding="utf-8")
    try:
        prm = load_params(f)
    except ParameterError as exc:
        event("refused")
        msg = str(exc)
        assert_one_line(msg, str(f))
        named = [k for k in doc if f"{k}:" in msg or f"{k}[" in msg or repr(k)[:10] in msg
                 or (k in RELATIONS and k in msg)]
        assert named or "TOML" in msg or "nested too deeply" in msg, msg
        return
    event("accepted")  # every value used exactly as given, nothing coerced
    for k, v in doc.items():
        assert k in FIELDS
        got = getattr(prm, k)
        if k in NUMERIC:
            assert type(v) in (int, float) and got == float(v), (k, v, got)
        elif k.startswith("rbf_"):
            assert np.array_equal(np.array(got, dtype=float), np.array(v, dtype=float))
        else:
            assert got == v, (k, v, got)


@given(st.binary(max_size=400))
def test_random_bytes_as_a_parameter_file(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("bin") / "p.toml"
    f.write_bytes(data)
    try:
        prm = load_params(f)
    except ParameterError as exc:
        assert_one_line(str(exc), str(f))
    else:
        assert isinstance(prm, Params)


@given(st.sampled_from(NUMERIC), st.one_of(st.floats(), st.booleans(), st.text(max_size=8),
                                           st.integers(-10**400, 10**400)))
def test_any_value_for_any_field_is_refused_by_name_or_used_as_given(name, v):
    try:
        prm = make_params({name: v})
    except ParameterError as exc:
        msg = str(exc)
        assert_one_line(msg)
        assert msg.startswith(f"{name}: ") and allowed_range(name) in msg or \
            any(r in msg for r in RELATIONS), msg
    else:
        assert type(v) in (int, float) and getattr(prm, name) == float(v)


# --- road tables ------------------------------------------------------------------------------

FORMATS = {"repr": repr, "fixed": lambda x: f"{x:.4f}", "exp": lambda x: f"{x:.3e}",
           "padded": lambda x: f"  {x!r} "}
HEADERS = {"none": None, "t,xr": ("t", "xr"), "xr,t": ("xr", "t"),
           "units": ("t (s)", "xr [m]"), "upper": ("T", "XR"), "extra": ("note", "xr", "t")}
CORRUPT = ("none", "none", "text", "swap", "dup", "one_row", "utf16", "nul", "big_xr",
           "extra_col")


@st.composite
def road_tables(draw):
    n = draw(st.integers(2, 15))
    ticks = np.cumsum(draw(st.lists(st.integers(1, 5000), min_size=n, max_size=n)))
    t = [float(k) / 1000 for k in ticks - ticks[0] + draw(st.integers(0, 100))]
    fmt = FORMATS[draw(st.sampled_from(sorted(FORMATS)))]
    xs = [fmt(x) for x in draw(st.lists(st.floats(-1, 1), min_size=n, max_size=n))]
    header = HEADERS[draw(st.sampled_from(sorted(HEADERS)))]
    corrupt = draw(st.sampled_from(CORRUPT))
    rows = [[repr(a), b] for a, b in zip(t, xs)]
    bad_row = draw(st.integers(0, n - 1))
    if corrupt == "text":
        token = draw(st.text(st.characters(blacklist_characters=',"\r\n\x00',
                                           blacklist_categories=("Cs",)), min_size=1,
                             max_size=10).map(str.strip).filter(
            lambda s: s and not s.startswith("#") and not _is_number(s)))
        rows[bad_row][draw(st.integers(0, 1))] = token
    elif corrupt == "swap":
        bad_row = max(bad_row, 1)
        rows[bad_row][0], rows[bad_row - 1][0] = rows[bad_row - 1][0], rows[bad_row][0]
    elif corrupt == "dup":
        rows.insert(bad_row + 1, list(rows[bad_row]))
        bad_row += 1
    elif corrupt == "one_row":
        rows = rows[:1]
    elif corrupt == "big_xr":
        rows[bad_row][1] = "50"
    elif corrupt == "extra_col" and header is None:
        rows[bad_row].append("1.0")
    elif corrupt == "extra_col":
        corrupt = "none"
    lines, line_of = [], []
    if header is not None:
        lines.append(",".join(header))
    for r in rows:
        if draw(st.integers(0, 5)) == 0:
            lines.append(draw(st.sampled_from(["", "# a comment, with a comma", "   "])))
        if header is None:
            cells = r
        else:
            by = {"t": r[0], "xr": r[1], "note": "x"}
            cells = [by[h.split()[0].lower()] for h in header]
        lines.append(",".join(cells))
        line_of.append(len(lines))
    text = draw(st.sampled_from(["\n", "\r\n"])).join(lines) + "\n"
    encoding = "utf-16" if corrupt == "utf16" else draw(st.sampled_from(["utf-8", "utf-8-sig"]))
    data = text.encode(encoding)
    if corrupt == "nul":
        data = data[:3] + b"\x00" + data[3:]
    ok = corrupt == "none"
    expected = (np.array([float(r[0]) for r in rows]), np.array([float(r[1]) for r in rows])) \
        if ok else None
    return data, expected, corrupt, (line_of[min(bad_row, len(line_of) - 1)] if line_of else 0)


def check_road(r, t, x):
    """The road reproduces its samples, ends at the last, and stays inside its data."""
    xr = r(t)[0]
    assert np.allclose(xr, x, rtol=0, atol=1e-12)
    assert r.end_time() == t[-1]
    for k in range(len(t) - 1):
        mid = r(np.linspace(t[k], t[k + 1], 7))[0]
        assert mid.min() >= min(x[k], x[k + 1]) - 1e-12
        assert mid.max() <= max(x[k], x[k + 1]) + 1e-12


@given(road_tables())
def test_generated_road_tables(tmp_path_factory, table):
    data, expected, corrupt, line = table
    f = tmp_path_factory.mktemp("road") / "road.csv"
    f.write_bytes(data)
    try:
        r = from_csv(f)
    except ValueError as exc:
        event(f"refused ({corrupt})")
        msg = str(exc)
        assert type(exc) is ValueError
        assert expected is None, msg  # a valid table was refused
        assert_one_line(msg, str(f))
        if corrupt in ("text", "swap", "dup", "big_xr", "extra_col"):
            assert f"row {line}" in msg, (line, msg)
        return
    event("accepted")
    assert expected is not None, f"{corrupt} accepted"
    check_road(r, *expected)


@given(st.one_of(st.binary(max_size=300), st.text(max_size=300).map(str.encode)))
def test_random_bytes_as_a_road_table(tmp_path_factory, data):
    f = tmp_path_factory.mktemp("rnd") / "rnd.csv"
    f.write_bytes(data)
    try:
        r = from_csv(f)
    except ValueError as exc:
        assert type(exc) is ValueError
        assert_one_line(str(exc), str(f))
    else:
        assert np.isfinite(r.end_time()) and r.table_t.size >= 2
        assert np.all(np.abs(r(r.table_t)[0]) <= 10.0)


def test_road_csv_huge_cell_and_markup_are_cut(tmp_path):
    f = tmp_path / "huge.csv"
    f.write_text("t,xr\n0,0\n1," + "9" * 100_000 + "x\n")
    with pytest.raises(ValueError) as e:
        from_csv(f)
    assert_one_line(str(e.value), str(f), "row 3")
    f.write_text("t,xr\n0,0\n1,[/b]\n")
    with pytest.raises(ValueError) as e:
        from_csv(f)
    assert_one_line(str(e.value), "row 3, column xr: '[/b]' is not a number")
    f.write_text("t,xr (" + "(" * 100_000 + "\n0,0\n")  # a huge header cell
    with pytest.raises(ValueError) as e:
        from_csv(f)
    assert_one_line(str(e.value), str(f), "row 1: the header must name")
    f.write_text("t,xr\n0,0\n1,\"" + "9" * 200_000 + "\"\n")  # beyond the csv field limit
    with pytest.raises(ValueError) as e:
        from_csv(f)
    assert_one_line(str(e.value), str(f), "row 3")


def test_road_csv_kinds(tmp_path):
    with pytest.raises(ValueError, match="must be a path"):
        from_csv(3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="road file not found"):
        from_csv(tmp_path / "missing.csv")
