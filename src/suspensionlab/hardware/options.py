"""The options of a hardware loop: what an ECU samples, how late it acts, what it can send.

:class:`Hardware` is the set of options :func:`suspensionlab.sim.sampled.simulate_sampled` closes
the loop with; :class:`SensorNoise` is the noise of the sensors it reads. Both are frozen,
validated pydantic models: a bad value is refused with the field's name and range.

The sensors (docs/hardware.md, "The loop"):

========================  ==========================================  ====================
sensor                    measures                                    default noise (1 s.d.)
========================  ==========================================  ====================
body accelerometer        as = d vs / dt (m/s^2), range +-50 m/s^2     200 ug/sqrt(Hz)
wheel accelerometer       au = d vu / dt (m/s^2), range +-500 m/s^2    1 mg/sqrt(Hz)
travel sensor (LVDT)      ST = xs - xu (m), range +-0.1 m              0.05 mm
pressure transducers (2)  PL (Pa), range +-25 MPa                      35 kPa (differential)
========================  ==========================================  ====================

An accelerometer's noise is a density: its s.d. per sample is density x sqrt(rate / 2) (the
anti-aliasing filter passes up to the Nyquist frequency), so it grows with the sample rate.
The levels are assumed, of the class of automotive parts: an automotive MEMS accelerometer is
specified at 100-300 ug/sqrt(Hz) (laboratory MEMS parts reach 20-80), a suspension LVDT or
ride-height sensor resolves about 0.02-0.05 % of its stroke, an industrial pressure
transducer is good to 0.1 % of a 25 MPa full scale (25 kPa), two of them make the
differential pressure. The spool position Av and the road are not measured (module
:mod:`suspensionlab.hardware.estimator` says how they are estimated).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictFloat,
    StrictInt,
    field_validator,
    model_validator,
)

from ..model.params import Params
from ..model.valve import rated_current_mA

Num = StrictFloat | StrictInt
G0 = 9.80665  # m/s^2 per g (standard gravity, for the accelerometer densities in g)

#: Sensor ranges of the ADC channels (SI): travel, body accel., wheel accel., pressure.
ADC_RANGES = (0.1, 50.0, 500.0, 25e6)
SENSORS = ("ST", "as", "au", "PL")


def _f(default, unit: str, what: str, **bounds):
    return Field(default, description=f"{what} ({unit})", **bounds)


class SensorNoise(BaseModel):
    """White measurement noise of the four sensors the ECU reads (module docstring)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    accel_body_ug_rthz: Annotated[Num, _f(200.0, "ug/sqrt(Hz)",
                                          "body accelerometer noise density", ge=0, le=1e6)]
    accel_wheel_ug_rthz: Annotated[Num, _f(1000.0, "ug/sqrt(Hz)",
                                           "wheel accelerometer noise density", ge=0, le=1e7)]
    travel_m: Annotated[Num, _f(5e-5, "m", "travel sensor noise, 1 s.d.", ge=0, le=0.1)]
    pressure_Pa: Annotated[Num, _f(35e3, "Pa", "differential pressure noise, 1 s.d.",
                                   ge=0, le=1e7)]

    def sigmas(self, rate_hz: float) -> tuple[float, float, float, float]:
        """Per-sample s.d. of (ST m, as m/s^2, au m/s^2, PL Pa) at ``rate_hz``.

        Parameters
        ----------
        rate_hz : float
            The sample rate, Hz (the noise bandwidth is half of it).
        """
        bw = math.sqrt(0.5 * rate_hz)
        return (float(self.travel_m), 1e-6 * G0 * self.accel_body_ug_rthz * bw,
                1e-6 * G0 * self.accel_wheel_ug_rthz * bw, float(self.pressure_Pa))


_PROFILE_RATES = {"ecu-500Hz": 500.0, "ecu-1kHz": 1000.0, "ecu-2kHz": 2000.0}


class Hardware(BaseModel):
    """How the ECU closes the loop (every option has a default: the ideal sampled loop).

    Parameters
    ----------
    rate_hz : float
        Sample rate, Hz (default 100 kHz, above the ~80 kHz the paper-gain NAC needs).
    delay_samples : int
        Computation delay: the current computed from the sample at t_k reaches the valve at
        t_{k + delay_samples} (0: at once).
    u_max_mA : float or None
        Current limit of the valve driver, mA (None: unlimited; the arena's rated valve is
        :func:`suspensionlab.model.valve.rated_current_mA`, 3.73 mA with the default parameters).
    noise : SensorNoise or None
        Sensor noise (None: noise-free); ``"realistic"`` gives :class:`SensorNoise` defaults.
    adc_bits, dac_bits : int or None
        Resolution of the ADC over each sensor's range (:data:`ADC_RANGES`) and of the current
        DAC over +-u_max (None: no quantisation). A reading outside the range saturates.
    estimator : "ideal" or "kalman"
        "ideal": the controller sees the true plant state and road (the paper's assumption;
        noise and ADC do not apply). "kalman": it sees the sensors, through a steady-state
        Kalman filter for xs, vs, xu, vu, xr, vr and the valve model for Av
        (:mod:`suspensionlab.hardware.estimator`).
    predictor : bool
        Compensate the computation delay (:mod:`suspensionlab.hardware.predictor`): the
        estimate is predicted ``delay_samples`` ahead on the design plant (eqs. 1-10) with the
        currents already sent, so the law acts on the state the valve will meet (needs a
        delay of at least one sample; default False).
    preview_m : float
        Road preview distance, m (0: no preview sensor). A look-ahead sensor reads the road
        height ``preview_m`` ahead of the wheel; the ECU buffers its readings, so a
        controller that reads the preview (``lqr_preview``, ``mpc_preview``) knows the road
        from the wheel to ``preview_m`` ahead (docs/predictive.md).
    preview_noise : float
        White noise of each preview reading, m (1 s.d.).
    preview_rate_hz : float or None
        The preview sensor's rate, Hz (None: the ECU's rate); the ECU rate must be a whole
        multiple of it. Between readings the ECU interpolates linearly.
    preview_bias_m : float
        A constant offset of every preview reading, m.
    preview_dropout : float
        Probability that a preview reading is lost (the ECU then interpolates over the gap,
        or holds the last reading).
    preview_speed_mps : float
        The vehicle speed, m/s, that turns the preview distance into time
        (preview_m / preview_speed_mps); give the road's speed.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    rate_hz: Annotated[Num, Field(100e3, gt=0, le=1e7, description="sample rate (Hz)")]
    delay_samples: Annotated[StrictInt, Field(0, ge=0, le=1000,
                                              description="computation delay (samples)")]
    u_max_mA: Annotated[Num | None, Field(None, gt=0, le=1e6,
                                          description="valve current limit (mA)")]
    noise: SensorNoise | None = None
    adc_bits: Annotated[StrictInt | None, Field(None, ge=4, le=32,
                                                description="ADC resolution (bits)")]
    dac_bits: Annotated[StrictInt | None, Field(None, ge=4, le=32,
                                                description="current DAC resolution (bits)")]
    estimator: Literal["ideal", "kalman"] = "ideal"
    predictor: StrictBool = False
    preview_m: Annotated[Num, Field(0.0, ge=0, le=50, description="road preview distance (m)")]
    preview_noise: Annotated[Num, Field(0.0, ge=0, le=0.1,
                                        description="preview reading noise, 1 s.d. (m)")]
    preview_rate_hz: Annotated[Num | None, Field(None, gt=0, le=1e7,
                                                 description="preview sensor rate (Hz)")]
    preview_bias_m: Annotated[Num, Field(0.0, ge=-0.1, le=0.1,
                                         description="preview reading bias (m)")]
    preview_dropout: Annotated[Num, Field(0.0, ge=0, lt=1,
                                          description="probability a preview reading is lost")]
    preview_speed_mps: Annotated[Num, Field(20.0, gt=0, le=100,
                                            description="vehicle speed of the preview (m/s)")]

    @field_validator("noise", mode="before")
    @classmethod
    def _noise(cls, v):
        if isinstance(v, str):
            if v.strip().lower() in ("realistic", "default"):
                return SensorNoise()
            if v.strip().lower() in ("none", "off"):
                return None
            raise ValueError(f"noise must be 'realistic', 'none', a SensorNoise or a table "
                             f"of its fields (got {v!r})")
        if isinstance(v, bool):
            raise ValueError("noise must be 'realistic', 'none', a SensorNoise or a table "
                             f"of its fields (got {v!r})")
        return v

    @model_validator(mode="after")
    def _consistent(self):
        # options that would otherwise be silently ignored are refused
        if self.estimator == "ideal" and (self.noise is not None or self.adc_bits is not None):
            raise ValueError("noise and adc_bits act on the sensors, which the ideal "
                             "estimator does not read: give estimator='kalman', or drop them")
        if self.dac_bits is not None and self.u_max_mA is None:
            raise ValueError("dac_bits needs u_max_mA: the current DAC spans +-u_max_mA")
        if self.predictor and self.preview_m > 0:
            raise ValueError("predictor and preview_m cannot be combined: the predictor "
                             "advances the state by the delay while the preview is read at "
                             "the current sample; use one of them")
        if self.predictor and self.delay_samples == 0:
            raise ValueError("predictor compensates the computation delay: it needs "
                             "delay_samples >= 1 (got 0)")
        if self.preview_m == 0 and (self.preview_noise or self.preview_bias_m
                                    or self.preview_dropout
                                    or self.preview_rate_hz is not None):
            raise ValueError("preview_noise, preview_bias_m, preview_dropout and "
                             "preview_rate_hz describe the preview sensor: give preview_m > 0, "
                             "or drop them")
        if self.preview_rate_hz is not None:
            ratio = self.rate_hz / self.preview_rate_hz
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
                raise ValueError(f"preview_rate_hz ({self.preview_rate_hz:g} Hz) must divide "
                                 f"the ECU rate rate_hz ({self.rate_hz:g} Hz) a whole number "
                                 "of times")
        return self

    def preview_samples(self) -> int:
        """The ECU samples the preview spans: round(preview_m / preview_speed_mps x rate_hz).

        Returns
        -------
        int
            0 without a preview sensor.
        """
        return int(round(self.preview_m / self.preview_speed_mps * self.rate_hz))

    @classmethod
    def ecu(cls, rate_hz: float = 1000.0, params=None, **changes) -> Hardware:
        """A realistic ECU: ``rate_hz``, one sample of delay, the rated valve current for
        ``params`` (default parameters: 3.73 mA), realistic sensor noise, 12-bit ADC and
        DAC, the Kalman estimator; ``changes`` override any field.

        Parameters
        ----------
        rate_hz : float
            The ECU's sample rate, Hz.
        params : Params, optional
            The parameters whose valve rating sets ``u_max_mA`` (default: the defaults).
        **changes
            Any field of :class:`Hardware`, overriding the ECU's value.
        """

        base = dict(rate_hz=rate_hz, delay_samples=1,
                    u_max_mA=rated_current_mA(params if params is not None else Params()),
                    noise=SensorNoise(), adc_bits=12, dac_bits=12, estimator="kalman")
        base.update(changes)
        return cls(**base)

    @classmethod
    def profile(cls, name: str, params=None) -> Hardware:
        """A named profile: "ideal" (the defaults) or "ecu-500Hz", "ecu-1kHz", "ecu-2kHz"
        (:meth:`ecu` at that rate), each also with the delay predictor ("ecu-1kHz-predictor").

        Parameters
        ----------
        name : str
            One of :data:`PROFILES` (case-insensitive).
        params : Params, optional
            As in :meth:`ecu`.
        """
        if not isinstance(name, str):
            raise TypeError(f"hardware profile must be a name (got {type(name).__name__})")
        key = {k.lower(): k for k in PROFILES}.get(name.strip().lower())
        if key is None:
            raise ValueError(f"unknown hardware profile {name!r}; choose one of "
                             f"{', '.join(PROFILES)}")
        if key == "ideal":
            return cls()
        base = key.removesuffix("-predictor")
        return cls.ecu(_PROFILE_RATES[base], params, predictor=base != key)

    def describe(self) -> str:
        """One line: rate, delay, limit, noise, resolution, estimator."""
        lim = "unlimited" if self.u_max_mA is None else f"<= {self.u_max_mA:.3g} mA"
        return (f"{self.rate_hz:g} Hz, delay {self.delay_samples}, current {lim}, "
                f"noise {'on' if self.noise else 'off'}, ADC "
                f"{self.adc_bits or '-'} bit, DAC {self.dac_bits or '-'} bit, "
                f"{self.estimator} estimator"
                + (f", preview {self.preview_m:g} m at {self.preview_speed_mps:g} m/s"
                   if self.preview_m else "")
                + (", delay predictor" if self.predictor else ""))


#: The names :meth:`Hardware.profile` takes: each ECU also with the delay predictor
#: (``"ecu-1kHz-predictor"``: :meth:`Hardware.ecu` with ``predictor=True``).
PROFILES = ("ideal", *_PROFILE_RATES, *(f"{k}-predictor" for k in _PROFILE_RATES))
