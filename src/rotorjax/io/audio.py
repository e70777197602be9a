"""WAV files of a results folder (``rotorjax listen``).

The housing response comes from the folder's ``housing.h5`` (a decoupled run,
:mod:`rotorjax.io.housing_file`) or from ``runup.h5`` itself (a coupled run records the
shells and measurement points); the clip is :func:`rotorjax.render_audio`'s, written as
16-bit PCM (read by every audio program) with ``scipy.io.wavfile``.
"""

from pathlib import Path

import numpy as np
import scipy.io.wavfile

from rotorjax.analysis.audio import AudioClip, parse_channel, render_audio
from rotorjax.dynamics.coupling import Coupling
from rotorjax.io.housing_file import HOUSING_FILE, read_housing_response
from rotorjax.io.results import ResultFileError, RunUpResult

PCM_FULL_SCALE = 32767


def write_wav(clip: AudioClip, path) -> Path:
    """Write ``clip`` as a mono 16-bit PCM WAV file; returns the path."""
    path = Path(path)
    pcm = np.round(np.clip(clip.samples, -1.0, 1.0) * PCM_FULL_SCALE).astype(np.int16)
    scipy.io.wavfile.write(path, clip.rate, pcm)
    return path


def folder_sources(folder, channel: str | None):
    """``(housing response or None, run-up result or None)`` that ``channel`` needs from
    a results folder (ResultFileError / ValueError with one line otherwise)."""
    from rotorjax.analysis.housing_summary import coupled_housing_response

    folder = Path(folder)
    kind = parse_channel(channel)[0] if channel is not None else "housing"
    runup = folder / "runup.h5"
    result = None
    if kind == "probe" or not (folder / HOUSING_FILE).is_file():
        if not runup.is_file():
            raise ResultFileError(f"{folder}: no runup.h5 or {HOUSING_FILE} (not a results "
                                  "folder)")
        result = RunUpResult.load(runup)
    if kind == "probe":
        return None, result
    if (folder / HOUSING_FILE).is_file():
        return read_housing_response(folder / HOUSING_FILE), result
    if result.data.attrs.get("coupling") != Coupling.COUPLED:
        raise ValueError(f"{folder}: no housing response ({HOUSING_FILE} of a decoupled run, "
                         "or a coupled run); for the rotor use --channel probe:<probe>:<x|y>")
    return coupled_housing_response(result), result


def listen(folder, out, channel: str | None = None, *, rate: int = 44100,
           quantity: str = "acceleration") -> AudioClip:
    """Render ``channel`` of a results folder and write it to ``out`` (a WAV file)."""
    housing, result = folder_sources(folder, channel)
    clip = render_audio(channel, housing=housing, data=result, rate=rate, quantity=quantity)
    write_wav(clip, out)
    return clip
