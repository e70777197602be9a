"""Synthetic run-up Datasets (schema of docs/results.md) with known whirl content.

A linear speed ramp, static offsets (gravity sag), a small synchronous unbalance whirl
and any number of subsynchronous whirls, each given by its film ("inner": the journal
whirls in its ring, the ring is still; "outer": journal and ring whirl together in the
outer film), its mode shape ("conical": the turbine journal in antiphase with the
compressor journal; "cylindrical": in phase), its frequency as a function of rotor speed,
its speed range and its amplitude in units of that film's clearance.
"""

from dataclasses import dataclass

import numpy as np
import xarray as xr

C_INNER = 12e-6
C_OUTER = 30e-6
BEARINGS = ("compressor", "turbine")
PROBE_LEVER = 1.6
"""The compressor-nose probe moves this many times the compressor journal."""


@dataclass(frozen=True)
class Whirl:
    film: str
    mode: str
    freq_hz: object
    """callable: rotor speed [Hz] -> whirl frequency [Hz]"""
    speed_range_hz: tuple[float, float]
    amplitude: float


def synthetic_runup(
    whirls=(),
    *,
    duration_s=2.0,
    speed_max_hz=1000.0,
    sample_rate_hz=8000.0,
    unbalance=0.05,
    noise=1e-3,
    seed=0,
) -> xr.Dataset:
    dt = 1.0 / sample_rate_hz
    time = np.arange(round(duration_s * sample_rate_hz)) * dt
    speed = speed_max_hz * time / duration_s
    angle = 2 * np.pi * np.cumsum(speed) * dt
    rng = np.random.default_rng(seed)
    inner_rel = np.zeros((time.size, 2), complex)  # (journal - ring) / C_i
    outer_rel = np.zeros((time.size, 2), complex)  # (ring - shell) / C_o
    inner_rel += -0.3j + unbalance * np.exp(1j * angle)[:, None]
    outer_rel += -0.2j
    for whirl in whirls:
        phase = 2 * np.pi * np.cumsum(whirl.freq_hz(speed)) * dt
        low, high = whirl.speed_range_hz
        envelope = whirl.amplitude * ((speed >= low) & (speed < high))
        turbine_sign = -1.0 if whirl.mode == "conical" else 1.0
        motion = (envelope * np.exp(1j * phase))[:, None] * np.array([1.0, turbine_sign])
        if whirl.film == "inner":
            inner_rel += motion
        else:
            outer_rel += motion
    for rel in (inner_rel, outer_rel):
        rel += noise * (rng.standard_normal(rel.shape) + 1j * rng.standard_normal(rel.shape))
    ring = outer_rel * C_OUTER
    journal = ring + inner_rel * C_INNER

    def xy(z):
        return np.stack([z.real, z.imag], axis=-1)

    dims3 = ("time", "bearing", "axis")
    return xr.Dataset(
        {
            "speed_hz": ("time", speed),
            "rotation_angle": ("time", angle),
            "probe_disp": (("time", "probe", "axis"), xy(PROBE_LEVER * journal[:, :1])),
            "journal_disp": (dims3, xy(journal)),
            "ring_disp": (dims3, xy(ring)),
            "shell_disp": (dims3, np.zeros(journal.shape + (2,))),
            "ring_speed_hz": (("time", "bearing"), 0.25 * speed[:, None] * np.ones((1, 2))),
            "eccentricity_inner": (("time", "bearing"), np.abs(inner_rel)),
            "eccentricity_outer": (("time", "bearing"), np.abs(outer_rel)),
            "shell_force": (dims3, np.zeros(journal.shape + (2,))),
            "clearance_inner": ("bearing", [C_INNER, C_INNER]),
            "clearance_outer": ("bearing", [C_OUTER, C_OUTER]),
        },
        coords={
            "time": time,
            "bearing": list(BEARINGS),
            "axis": ["x", "y"],
            "probe": ["compressor_nose"],
        },
        attrs={"rotorjax_version": "test", "status": "ok", "coupling": "rigid"},
    )
