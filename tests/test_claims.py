"""The paper's qualitative claims (docs/model.md sections 6-7) as assertions, with the calibrated
defaults on the unilateral-contact plant. A claim this plant does not reproduce is marked
xfail(strict=True): it documents the negative result and will flag the day it starts to hold.
See docs/claims.md for the numbers."""

import pytest

from suspensionlab.studies.paper.claims import evaluate_claims


@pytest.fixture(scope="module")
def claims(cases):
    return {r["id"]: r for r in evaluate_claims(cases)}


HOLDING = ["T3-pos", "C1-tire", "C1-tire-osc", "C1-comp", "C1-vs-passive", "C1-st", "C1-st-osc",
           "C2-annc-lift", "C2-passive-lift", "C2-comp", "C2-st-osc", "C3-nac", "C3-annc",
           "C4-nac", "C4-annc", "X-annc-comp", "X-nac-comp", "X-passive-below", "X-annc-pl"]


@pytest.mark.parametrize("cid", HOLDING)
def test_claim_holds(claims, cid):
    assert claims[cid]["holds"], claims[cid]


@pytest.mark.xfail(strict=True, reason="Case 2: the NAC lifts off for up to ~40 ms on the "
                   "pothole; the actuator saturates (|PL| -> Ps) - docs/claims.md")
def test_case2_nac_keeps_contact(claims):
    assert claims["C2-nac-contact"]["holds"], claims["C2-nac-contact"]


@pytest.mark.xfail(strict=True, reason="Case 2: |PL| reaches 1.4 Ps while the piston pumps "
                   "against a saturated valve - docs/claims.md")
def test_nac_pressure_below_supply(claims):
    assert claims["X-nac-pl"]["holds"], claims["X-nac-pl"]


@pytest.mark.xfail(strict=True, reason="Table 3: the NAC's velocity tracking error is 16.6 % "
                   "on Case 1 (paper 13 %, on the unstated road of ref. [37]) - docs/claims.md")
def test_table3_velocity_error(claims):
    assert claims["T3-vel"]["holds"], claims["T3-vel"]


def test_nac_pressure_below_supply_off_case2(cases):
    for c in (1, 3, 4):
        assert cases["nac", c].metrics["pl_max_abs"] < cases["nac", c].params.Ps


def test_case2_liftoff_is_shorter_with_the_nac(cases):
    """What does hold in Case 2: the NAC spends less time in the air than passive and ANNC."""
    air = {s: sum(b - a for a, b in cases[s, 2].metrics["liftoff_intervals"])
           for s in ("nac", "annc", "passive")}
    assert air["nac"] < air["passive"] < air["annc"]


def test_case1_st_peaks_match_paper(cases):
    """Case 1 peak travel: the paper prints -0.052 m (NAC) and -0.059 m (ANNC)."""
    assert cases["nac", 1].metrics["st_min"] == pytest.approx(-0.052, abs=0.002)
    assert cases["annc", 1].metrics["st_min"] == pytest.approx(-0.059, abs=0.002)


def test_every_claim_has_a_row(claims):
    expected = {"T3-pos", "T3-vel", "C1-tire", "C1-tire-osc", "C1-comp", "C1-vs-passive",
                "C1-st", "C1-st-osc", "C2-nac-contact", "C2-annc-lift", "C2-passive-lift",
                "C2-comp", "C2-st-osc", "C3-nac", "C3-annc", "C4-nac", "C4-annc"}
    assert expected <= set(claims)


@pytest.mark.parametrize("extra", [
    {"rbf_range": (0.1, 1.0, 10.0, 2.0, 0.1, 0.1, 2.0, 0.02, 2.0)},  # RBF ranges x2
    {"Fc0": 100.0, "Fs0": 50.0, "sigma_f": 250.0},  # friction x5
    {"Ku": 2.72e-6},
])
def test_verdicts_do_not_depend_on_assumed_parameters(claims, extra):
    """The assumed parameters (not in the paper) must not drive a conclusion."""
    from suspensionlab import simulate

    runs = {(s, c): simulate(s, case=c, params=extra) for s in ("nac", "annc", "passive")
            for c in (1, 2, 3, 4)}
    varied = {r["id"]: r["holds"] for r in evaluate_claims(runs)}
    assert varied == {k: v["holds"] for k, v in claims.items()}


# --- the two tire-contact readings (errata E4): the measure and the comparison ---------------

import numpy as np  # noqa: E402
from hypothesis import given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from suspensionlab.studies.paper.claims import (  # noqa: E402
    PAPER_CASE2_INTERVALS,
    compare_readings,
    interval_jaccard,
    interval_length,
    interval_mismatch,
    interval_union,
    printed_intervals,
)


def test_interval_measure_on_hand_made_intervals():
    assert interval_mismatch([[0.0, 1.0]], [[0.5, 1.5]]) == pytest.approx(1.0)
    assert interval_jaccard([[0.0, 1.0]], [[0.5, 1.5]]) == pytest.approx(0.5 / 1.5)
    # overlapping intervals of one set count once; order does not matter
    assert interval_union([[0.5, 1.0], [0.0, 0.6], [2.0, 3.0]]) == [[0.0, 1.0], [2.0, 3.0]]
    assert interval_mismatch([[0.5, 1.0], [0.0, 0.6]], [[0.0, 1.0]]) == pytest.approx(0.0)
    assert interval_jaccard([[0.5, 1.0], [0.0, 0.6]], [[0.0, 1.0]]) == pytest.approx(1.0)
    # disjoint sets: everything mismatches, no overlap
    assert interval_mismatch([[0.0, 1.0]], [[2.0, 3.0]]) == pytest.approx(2.0)
    assert interval_jaccard([[0.0, 1.0]], [[2.0, 3.0]]) == 0.0
    # one set empty: the other's whole length; both empty: a perfect match
    assert interval_mismatch([], [[0.1, 0.4]]) == pytest.approx(0.3)
    assert interval_jaccard([], [[0.1, 0.4]]) == 0.0
    assert interval_mismatch([], []) == 0.0 and interval_jaccard([], []) == 1.0
    # two ours inside one printed: 0.56-0.61 against 0.565-0.58, 0.59-0.606
    ours, paper = [[0.565, 0.58], [0.59, 0.606]], [[0.56, 0.61]]
    assert interval_mismatch(ours, paper) == pytest.approx(0.05 - 0.031)
    assert interval_jaccard(ours, paper) == pytest.approx(0.031 / 0.05)
    with pytest.raises(ValueError, match="ends before it starts"):
        interval_length([[1.0, 0.5]])


def test_printed_instant_is_read_at_the_printing_resolution():
    """The paper prints times to 0.01 s: the NAC's instant at 0.68 s is [0.675, 0.685] s; a
    zero-length set would make every NAC reading a perfect or a null match."""
    assert printed_intervals([[0.68, 0.68], [2.12, 2.13]]) == [
        [pytest.approx(0.675), pytest.approx(0.685)], [2.12, 2.13]]
    assert interval_mismatch([[0.675, 0.685]], printed_intervals([[0.68, 0.68]])) \
        == pytest.approx(0.0, abs=1e-12)
    assert interval_mismatch([], printed_intervals([[0.68, 0.68]])) == pytest.approx(0.01)


_ivs = st.lists(st.tuples(st.integers(0, 60), st.integers(0, 20)).map(
    lambda p: [p[0], p[0] + p[1]]), max_size=5)


@given(_ivs, _ivs)
def test_interval_measure_matches_counting_cells(a, b):
    """Against brute force on unit cells (integer ends): the symmetric difference and the
    Jaccard overlap of the covered sets, scaled to seconds by 0.01."""
    cells = lambda iv: {k for lo, hi in iv for k in range(lo, hi)}  # noqa: E731
    ca, cb = cells(a), cells(b)
    sa = [[x * 0.01, y * 0.01] for x, y in a]
    sb = [[x * 0.01, y * 0.01] for x, y in b]
    assert interval_mismatch(sa, sb) == pytest.approx(0.01 * len(ca ^ cb), abs=1e-9)
    assert interval_mismatch(sa, sb) == pytest.approx(interval_mismatch(sb, sa), abs=1e-12)
    j = len(ca & cb) / len(ca | cb) if ca | cb else 1.0
    assert interval_jaccard(sa, sb) == pytest.approx(j, abs=1e-9)


def test_paper_case2_intervals_are_the_printed_ones():
    """The structured Case 2 intervals the measure uses are the report's printed strings."""
    from suspensionlab.apps.report import PAPER

    fmt = lambda iv: ", ".join(f"{a:.2f}-{b:.2f}" for a, b in iv)  # noqa: E731
    assert PAPER[2]["annc"]["overload"] == fmt(PAPER_CASE2_INTERVALS["annc"]) + " s"
    assert PAPER[2]["passive"]["overload"] == fmt(PAPER_CASE2_INTERVALS["passive"]) + " s"
    assert PAPER_CASE2_INTERVALS["nac"] == [[0.68, 0.68], [2.12, 2.13]]
    assert "0.68, 2.12-2.13" in PAPER[2]["nac"]["liftoff"]


@pytest.fixture(scope="module")
def linear_cases():
    from suspensionlab import simulate

    return {(s, c): simulate(s, case=c, params={"tire_contact": "linear"})
            for s in ("nac", "annc", "passive") for c in (1, 2, 3, 4)}


@pytest.fixture(scope="module")
def readings(cases, linear_cases):
    return compare_readings({"unilateral": cases, "linear": linear_cases})


def test_readings_keep_the_default_verdicts(claims, readings):
    """The unilateral column is evaluate_claims on the default runs, claim for claim."""
    assert [c["id"] for c in readings["claims"]] == list(claims)
    for c in readings["claims"]:
        assert c["unilateral"] == claims[c["id"]]["holds"], c["id"]
        assert c["ours_unilateral"] == claims[c["id"]]["ours"], c["id"]
        assert isinstance(c["linear"], bool)
    assert readings["held"]["unilateral"] == sum(v["holds"] for v in claims.values())


def test_linear_reading_is_really_another_plant(cases, linear_cases, readings):
    """The linear runs are the linear tire's: the ANNC's Case 2 liftoffs differ."""
    assert (linear_cases["annc", 2].metrics["liftoff_intervals"]
            != cases["annc", 2].metrics["liftoff_intervals"])
    with pytest.raises(ValueError, match="tire_contact = 'unilateral'"):
        compare_readings({"unilateral": cases, "linear": cases})


def test_reading_measure_is_computed_as_documented(cases, linear_cases, readings):
    """Recomputed independently on a 10-us grid of indicator functions: the total mismatch
    (symmetric difference, printed instants widened to +-5 ms) over passive, ANNC and NAC, and
    the verdict is the reading with the smaller liftoff mismatch."""
    grid = np.arange(0.0, 3.0, 1e-5) + 0.5e-5
    dt = 1e-5

    def ind(iv):
        m = np.zeros(grid.size, bool)
        for a, b in iv:
            m |= (grid >= a) & (grid <= b)
        return m

    printed = {"passive": [[0.57, 0.61]],
               "annc": [[0.56, 0.61], [0.68, 0.72], [2.12, 2.18], [2.24, 2.26]],
               "nac": [[0.675, 0.685], [2.12, 2.13]]}
    for q in ("liftoff_intervals", "overload_intervals"):
        for rd, runs in (("unilateral", cases), ("linear", linear_cases)):
            tot = sum(dt * np.sum(ind(runs[s, 2].metrics[q]) ^ ind(p))
                      for s, p in printed.items())
            assert readings["case2"]["totals"][q][rd]["mismatch_s"] == pytest.approx(
                tot, abs=1e-4), (q, rd)
    tot = readings["case2"]["totals"]["liftoff_intervals"]
    expect = min(tot, key=lambda rd: tot[rd]["mismatch_s"])
    assert readings["better"] == expect
    assert readings["verdict"].startswith(f"The {expect} reading matches")
    assert f"{tot['unilateral']['mismatch_s'] * 1e3:.0f} ms (unilateral)" in readings["verdict"]
