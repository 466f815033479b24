"""The hardware comparison and the preset's targets (suspensionlab.studies.onhardware)."""

from __future__ import annotations

import pandas as pd
import pytest

from suspensionlab.hardware import Hardware
from suspensionlab.model.params import Params
from suspensionlab.studies import onhardware as H

LABEL = "NAC hardware-1kHz"


def _frame(changes: dict | None = None) -> pd.DataFrame:
    """A frame where every target holds; ``changes`` maps (road, column) to a value."""
    rows = []
    for road in (*[f"case{i}" for i in range(1, 5)], H.ISO_ROAD):
        rows.append(dict(entry=LABEL, system="nac", road=road, rate_hz=1000.0, status="ok",
                         limit_cycle=False, lc_rms_mA=0.01, lc_threshold_mA=0.19,
                         lc_assessed=True, u_peak_sampled_mA=2.0, u_cmd_peak_mA=2.0,
                         st_min=-0.05, st_max=0.05, aw_rms_vs_passive=0.7,
                         tire_load_rms_vs_passive=0.95))
    df = pd.DataFrame(rows)
    for (road, col), v in (changes or {}).items():
        df.loc[df.road == road, col] = v
    return df


def _verdicts(df) -> dict[str, bool]:
    return {t["id"]: t["holds"] for t in H.targets(df, LABEL)}


def test_every_target_holds_on_a_frame_that_meets_them():
    assert all(_verdicts(_frame()).values())
    assert set(_verdicts(_frame())) == {"H-no-lc", "H-current", "H-C3-travel", "H-C4-travel",
                                        "H-iso-comfort"}


@pytest.mark.parametrize("change, failing", [
    ({("case2", "limit_cycle"): True}, "H-no-lc"),
    ({("case4", "u_cmd_peak_mA"): 3.8}, "H-current"),
    ({("case3", "st_min"): -0.0601}, "H-C3-travel"),
    ({("case4", "st_max"): 0.08}, "H-C4-travel"),
    ({(H.ISO_ROAD, "aw_rms_vs_passive"): 0.81}, "H-iso-comfort"),
    ({(H.ISO_ROAD, "tire_load_rms_vs_passive"): 1.01}, "H-iso-comfort"),
])
def test_each_target_fails_on_its_own_violation(change, failing):
    v = _verdicts(_frame(change))
    assert not v[failing]
    assert all(ok for k, ok in v.items() if k != failing)


def test_a_diverged_case_fails_the_loop_targets():
    v = _verdicts(_frame({("case1", "status"): "diverged"}))
    assert not v["H-no-lc"] and not v["H-current"]


def test_targets_need_runs_of_the_label():
    with pytest.raises(ValueError, match="no runs"):
        H.targets(_frame(), "another")


def test_compare_gives_ratios_to_passive_on_the_same_road():
    e = [H.Entry("passive", "passive", Params()),
         H.Entry("LQR", "lqr", Params(lqr_u_ref_mA=1.0))]
    df = H.compare(e, roads=("case1",), workers=1)
    p = df[df.system == "passive"].iloc[0]
    q = df[df.system == "lqr"].iloc[0]
    assert p.aw_rms_vs_passive == 1.0 and p.tire_load_rms_vs_passive == 1.0
    assert q.aw_rms_vs_passive == pytest.approx(q.aw_rms / p.aw_rms)
    assert q.u_peak_sampled_mA <= 3.73 * (1 + 1e-9)  # the ECU's rated current


def test_every_default_entry_builds_its_ecu_at_every_rate():
    """The entries reproduce's hardware section runs: each one's ECU (its predictor, its
    preview sensor) is a valid Hardware at every rate of the table, so the table is built
    before any run (a preview dict once landed in ``predictor`` and crashed reproduce)."""
    entries = H.default_entries()
    assert {"lqr_preview", "mpc", "mpc_preview"} <= {e.system for e in entries}
    for e in entries:
        for rate in H.RATES_HZ:
            hw = Hardware.ecu(rate, params=e.params, predictor=e.predictor, **e.hardware)
            assert hw.predictor == e.predictor
            assert hw.preview_m == e.hardware.get("preview_m", 0.0)
    with pytest.raises(TypeError, match="positional"):  # options by name only
        H.Entry("x", "lqr_preview", Params(), {"preview_m": 5.0})
    with pytest.raises(TypeError, match="predictor must be True or False"):
        H.Entry("x", "lqr_preview", Params(), predictor={"preview_m": 5.0})


def test_a_run_the_loop_refuses_is_a_row_not_a_crash():
    e = H.Entry("LQ preview 25 m", "lqr_preview", Params(),
                hardware={"preview_m": 25.0, "preview_speed_mps": 20.0})  # 1250 samples
    row = H.run_one(e, "case1", Hardware.ecu(1000.0, params=Params(), **e.hardware), 0)
    assert row["status"] == "refused" and "preview" in row["detail"]
