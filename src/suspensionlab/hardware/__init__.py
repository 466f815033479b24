"""The hardware loop: an ECU's sample rate, delay, converters, sensors and estimator.

:class:`Hardware` holds the options :func:`suspensionlab.sim.sampled.simulate_sampled` closes the
loop with; :mod:`.estimator` designs the Kalman filter for the states the ECU does not
measure; :mod:`.ecu` is the compiled side (docs/hardware.md).

>>> from suspensionlab.hardware import Hardware
>>> Hardware.ecu(1000.0).describe()
'1000 Hz, delay 1, current <= 3.73 mA, noise on, ADC 12 bit, DAC 12 bit, kalman estimator'
"""

from .options import PROFILES, Hardware, SensorNoise

__all__ = ["Hardware", "SensorNoise", "PROFILES"]
