"""``rotorjax listen``: a run-up as a WAV file (a housing, shell or probe channel)."""

from pathlib import Path
from typing import Annotated

import typer

from rotorjax.cli.application import EXIT_WRITE_FAILED, fail, say


def listen(
    folder: Annotated[Path, typer.Argument(help="results folder of a decoupled or coupled "
                                                "run-up (or any run-up, for rotor probes)")],
    out: Annotated[Path | None, typer.Option(help="WAV file to write (default DIR/runup.wav)")
                   ] = None,
    channel: Annotated[str | None, typer.Option(
        help="housing:<point>:<x|y|z> (default: the first, compressor-side point in x), "
             "shell:<bearing>:<x|y> or probe:<probe>:<x|y>")] = None,
    rate: Annotated[int, typer.Option(help="sample rate, 44100 or 48000 Hz")] = 44100,
    quantity: Annotated[str, typer.Option(
        help="acceleration, velocity or displacement")] = "acceleration",
) -> None:
    """The run-up as sound: a channel's acceleration over the run's real duration, resampled
    to an audio rate and normalised, as a 16-bit WAV file."""
    from rotorjax.io.audio import listen as write_clip
    from rotorjax.io.results import ResultFileError

    if not folder.is_dir():
        fail(f"FOLDER: {folder} is not a folder")
    out = folder / "runup.wav" if out is None else out
    try:
        clip = write_clip(folder, out, channel, rate=rate, quantity=quantity)
    except (ResultFileError, ValueError) as error:
        fail(str(error))
    except OSError as error:
        fail(f"--out: cannot write {out}: {error.strerror or error}", EXIT_WRITE_FAILED)
    say(f"wrote {out}: {clip.channel} {clip.quantity}, {clip.duration_s:.2f} s at "
        f"{clip.rate} Hz (full scale {clip.scale:.3g} {clip.unit})")
