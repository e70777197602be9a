"""Audio of a run-up: one channel of the housing (or rotor) motion as a sound clip.

The constant tone of a turbocharger is heard as the housing surface's vibration; the
clip is that channel's acceleration (default; or velocity, displacement) over the
run-up's real duration, resampled from the simulation's output rate to an audio rate
(44.1 or 48 kHz) by polyphase filtering with an anti-aliasing FIR filter
(``scipy.signal.resample_poly``, a Kaiser-window design; Crochiere and Rabiner,
*Multirate Digital Signal Processing*, 1983, Ch. 2), its mean removed and normalised to
a peak of ``peak`` (default 0.9 of full scale).

The derivatives are second-order central differences of the uniformly sampled record
(``numpy.gradient``); at 70 kHz output a 1 kHz tone's acceleration is off by
``(2 pi f dt)^2 / 12 = 0.07 %`` (Fornberg 1988, the truncation error of the central
difference). Channels (``channel`` strings):

- ``"housing:<point>:<x|y|z>"``: a housing measurement point (default: the first,
  the compressor side, in x, the direction the paper reads its peaks from);
- ``"shell:<bearing>:<x|y>"``: a bearing shell of the housing response;
- ``"probe:<probe>:<x|y>"``: a rotor probe of the run-up.

Post-processing of finished results with SciPy (not jit-able).
"""

from fractions import Fraction

import equinox as eqx
import numpy as np

from rotorjax.analysis.waterfall import as_dataset, sample_step

AUDIO_RATES = (44100, 48000)
QUANTITIES = {"displacement": 0, "velocity": 1, "acceleration": 2}
UNITS = {"displacement": "m", "velocity": "m/s", "acceleration": "m/s^2"}
DEFAULT_PEAK = 0.9
MAX_DENOMINATOR = 10_000


class AudioClip(eqx.Module):
    """A mono sound clip: ``samples`` (float32 in [-1, 1]) at ``rate`` [Hz].

    ``scale``: the physical value of full scale 1.0 (in ``unit``), so that
    ``samples * scale`` is the channel's signal; ``channel``, ``quantity`` as rendered;
    ``start_time_s`` the record time of the first sample.
    """

    samples: np.ndarray
    rate: int = eqx.field(static=True)
    scale: float = eqx.field(static=True)
    start_time_s: float = eqx.field(static=True)
    channel: str = eqx.field(static=True)
    quantity: str = eqx.field(static=True)
    unit: str = eqx.field(static=True)

    @property
    def duration_s(self) -> float:
        return self.samples.shape[0] / self.rate


def parse_channel(channel: str) -> tuple[str, str, str]:
    """``(kind, name, direction)`` of a channel string (ValueError naming the format)."""
    parts = channel.split(":")
    kinds = {"housing": "xyz", "shell": "xy", "probe": "xy"}
    if len(parts) != 3 or parts[0] not in kinds or parts[2] not in tuple(kinds[parts[0]]):
        raise ValueError(f"channel: {channel!r}; expected housing:<point>:<x|y|z>, "
                         "shell:<bearing>:<x|y> or probe:<probe>:<x|y>")
    return parts[0], parts[1], parts[2]


def default_channel(housing) -> str:
    """The first housing measurement point in x (or, with no points, the first shell)."""
    if housing is None:
        raise ValueError("channel: no housing response to listen to (a rigid run: use "
                         "probe:<probe>:<x|y>)")
    if housing.probe_names:
        return f"housing:{housing.probe_names[0]}:x"
    return f"shell:{housing.bearing_names[0]}:x"


def channel_signal(channel: str, housing=None, data=None) -> tuple[np.ndarray, np.ndarray]:
    """``(time_s, displacement)`` of one channel of a housing response or run-up Dataset."""
    kind, name, direction = parse_channel(channel)
    if kind == "probe":
        if data is None:
            raise ValueError(f"channel: {channel!r} needs the run-up result")
        data = as_dataset(data)
        names = [str(p) for p in data["probe"].values]
        if name not in names:
            raise ValueError(f"channel: no rotor probe {name!r}; known: {names}")
        return (np.asarray(data["time"].values, dtype=float),
                data["probe_disp"].sel(probe=name, axis=direction).values.astype(float))
    if housing is None:
        raise ValueError(f"channel: {channel!r} needs a housing response (a decoupled or "
                         "coupled run)")
    names = housing.probe_names if kind == "housing" else housing.bearing_names
    if name not in names:
        raise ValueError(f"channel: no {kind} {name!r}; known: {list(names)}")
    values = housing.probe_disp if kind == "housing" else housing.shell_disp
    signal = np.asarray(values)[:, names.index(name), "xyz".index(direction)]
    return np.asarray(housing.time, dtype=float), signal.astype(float)


def render_audio(
    channel: str | None = None,
    *,
    housing=None,
    data=None,
    rate: int = 44100,
    quantity: str = "acceleration",
    peak: float = DEFAULT_PEAK,
) -> AudioClip:
    """The clip of ``channel`` (module docstring; default :func:`default_channel`).

    ``housing``: a :class:`rotorjax.HousingResponse` (decoupled, or of a coupled run);
    ``data``: the run-up Dataset / ``RunUpResult`` (for rotor probes); ``rate``: 44100
    or 48000; ``quantity``: ``"acceleration"``, ``"velocity"`` or ``"displacement"``.
    """
    import scipy.signal  # here: its import costs 0.65 s of every process's start

    if rate not in AUDIO_RATES:
        raise ValueError(f"rate: {rate}, choose from {', '.join(map(str, AUDIO_RATES))}")
    if quantity not in QUANTITIES:
        raise ValueError(f"quantity: {quantity!r}, choose from {', '.join(QUANTITIES)}")
    if not 0 < peak <= 1:
        raise ValueError(f"peak: must lie in (0, 1], got {peak}")
    channel = default_channel(housing) if channel is None else channel
    time_s, signal = channel_signal(channel, housing, data)
    dt = sample_step(time_s)
    for _ in range(QUANTITIES[quantity]):
        signal = np.gradient(signal, dt)
    ratio = Fraction(rate * dt).limit_denominator(MAX_DENOMINATOR)
    resampled = scipy.signal.resample_poly(signal - signal.mean(), ratio.numerator,
                                           ratio.denominator)
    top = float(np.max(np.abs(resampled))) if resampled.size else 0.0
    scale = top / peak if top > 0 else 1.0
    return AudioClip(
        samples=(resampled / scale).astype(np.float32), rate=int(rate), scale=scale,
        start_time_s=float(time_s[0]), channel=channel, quantity=quantity,
        unit=UNITS[quantity])
