"""What the commands share in reading their input: the model (``--preset`` or
``--config``), the ramp / tolerance / end-time flags, and the ``--out`` folder."""

import math
from pathlib import Path

from rotorjax.cli.application import fail

ROTOR_PRESETS = ("passenger-car",)
LOCK_FILE = ".rotorjax.lock"


def check_preset(preset: str) -> None:
    if preset not in ROTOR_PRESETS:
        fail(f"--preset: unknown preset {preset!r}; choose from {', '.join(ROTOR_PRESETS)}")


def _positive_finite(value, flag, unit=""):
    if not (math.isfinite(value) and value > 0):
        fail(f"{flag}: must be a finite number > 0{unit}, got {value}")


def check_run_flags(speed_max, ramp_rate, rtol, atol, t_end):
    """The ramp, tolerance and end-time flags of run-up and sweep: positive and finite."""
    _positive_finite(speed_max, "--speed-max", " Hz")
    _positive_finite(ramp_rate, "--ramp-rate", " Hz/s")
    _positive_finite(rtol, "--rtol")
    _positive_finite(atol, "--atol")
    if t_end is not None:
        _positive_finite(t_end, "--t-end", " s")


def output_folder(out: Path):
    """``out`` as a writable folder, locked for this process (the lock is returned)."""
    from rotorjax.io.lock import LockedError, OutputLock

    make_folder(out)
    try:
        return OutputLock(out / LOCK_FILE, f"--out {out}").acquire()
    except LockedError as error:
        fail(f"--out: {error}")
    except OSError as error:
        fail(f"--out: cannot write into {out}: {error.strerror or error}")


def make_folder(out: Path) -> None:
    if out.exists() and not out.is_dir():
        fail(f"--out: {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        fail(f"--out: cannot create {out}: {error.strerror or error}")


def preset_housing():
    """The preset's unreduced housing and its mass [kg]."""
    from rotorjax.model.housing_frame import (
        HousingFrameParams,
        housing_frame_mass,
        passenger_car_housing,
    )

    return passenger_car_housing(), float(housing_frame_mass(HousingFrameParams()))


def turbocharger(preset: str, config: Path | None, with_housing: bool = False):
    """``(model, housing, housing_mass_kg)`` of ``--config`` or ``--preset``
    (``rotorjax.io.config.ModelFile``): ``housing`` unreduced (None without one),
    ``model.housing`` its reduction. ``with_housing``: the preset gets its housing, and a
    model file must have one (a model file keeps its housing either way)."""
    from rotorjax.io.config import ConfigError, ModelFile, load_model_file

    if config is not None:
        try:
            loaded = load_model_file(config)
        except (ConfigError, OSError) as error:
            fail(f"--config: {error}")
        if with_housing and loaded.housing is None:
            fail(f"--coupling: no housing in {config.name}: add a [housing] table (see "
                 "rotorjax.io.config) for --coupling decoupled or coupled")
        return loaded
    from rotorjax.presets import passenger_car

    check_preset(preset)
    return ModelFile(passenger_car(housing=with_housing),
                     *(preset_housing() if with_housing else (None, None)))
