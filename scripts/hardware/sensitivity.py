"""Which element of the 1 kHz ECU costs the comfort (docs/hardware.md, "What costs the
comfort"): the presets on ISO 8608 class C at 20 m/s with one element of Hardware.ecu(1000)
removed at a time.

    python scripts/hardware/sensitivity.py
"""

from __future__ import annotations

import warnings

from suspensionlab import presets
from suspensionlab.hardware import Hardware
from suspensionlab.road.events import parse_road_spec
from suspensionlab.scoring.scores import scores
from suspensionlab.sim.sampled import simulate_sampled

ROAD = "iso:C@20:len=100"


def main() -> None:
    rd = parse_road_spec(ROAD).build(0)
    ref = scores(simulate_sampled("passive", road=rd, t_end=5.0))
    ecu = Hardware.ecu(1000.0)
    variants = {
        "ECU (all)": ecu,
        "no sensor noise": ecu.model_copy(update={"noise": None}),
        "no ADC/DAC": ecu.model_copy(update={"adc_bits": None, "dac_bits": None}),
        "no delay": ecu.model_copy(update={"delay_samples": 0}),
        "true state (ideal estimator)": ecu.model_copy(update={"estimator": "ideal",
                                                                "noise": None,
                                                                "adc_bits": None}),
        "no current limit": ecu.model_copy(update={"u_max_mA": None, "dac_bits": None}),
        "ideal 1 kHz (none of them)": Hardware(rate_hz=1000.0),
    }
    print(f"{'':30s} " + " | ".join(f"{n:>26s}" for n in ("hardware-1kHz", "lqr-1kHz")))
    for name, hw in variants.items():
        cells = []
        for system, preset in (("nac", "hardware-1kHz"), ("lqr", "lqr-1kHz")):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                r = simulate_sampled(system, road=rd, t_end=5.0, params=presets.load(preset),
                                     hardware=hw)
            s = scores(r)
            cells.append(f"Wk {s['aw_rms'] / ref['aw_rms']:.3f} tire "
                         f"{s['tire_load_rms'] / ref['tire_load_rms']:.3f} "
                         f"u {r.diagnostics['u_peak_sampled_mA']:.3g}")
        print(f"{name:30s} " + " | ".join(f"{c:>26s}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
