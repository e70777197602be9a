"""A user's turbocharger model from a TOML file (SI units throughout).

Layout (every key SI; see examples/turbocharger.toml)::

    [rotor]
    nodes = [0.0, 0.005, ...]            # m, along z from the compressor nose
    outer_diameters = [0.007, ...]       # m, one per element
    inner_diameters = [...]              # optional
    material = { E = 211e9, G = 81.2e9, rho = 7810.0 }
    disks = [ { node = 3, mass = 0.035, Ip = 5.6e-6, Id = 4.0e-6 }, ... ]
    unbalances = [ { node = 3, mass_radius = 1e-7, phase = 0.0 }, ... ]

    [[bearings]]                         # one table per bearing, compressor side first
    name = "compressor"
    node = 10
    ring_mass = 2.5e-3
    ring_inertia = 5.7e-8
    inner = { radius = 3.5e-3, length = 4.5e-3, clearance = 12e-6, viscosity = 6e-3 }
    outer = { radius = 5.75e-3, length = 5.5e-3, clearance = 29e-6, viscosity = 10e-3 }

    [probes]                             # name = node
    compressor_nose = 0

    [model]                              # optional
    n_modes = 8
    gravity = 9.81

Errors name the missing or bad key.
"""

import tomllib
from pathlib import Path

from rotorjax.model.disk import Disk, Unbalance
from rotorjax.model.films import Film
from rotorjax.model.floating_ring import FloatingRingBearing
from rotorjax.model.materials import Material
from rotorjax.model.rotor import Rotor
from rotorjax.model.shaft import Shaft
from rotorjax.model.turbocharger import Turbocharger


class ConfigError(ValueError):
    """A model file that cannot be turned into a model; the message names the key."""


def _get(table, key, where):
    try:
        return table[key]
    except KeyError:
        raise ConfigError(f"{where}: missing key {key!r}") from None


def _build(where, factory, kwargs):
    try:
        return factory(**kwargs)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{where}: {error}") from error


def model_from_dict(config: dict) -> Turbocharger:
    """Build a :class:`Turbocharger` from the parsed TOML tables (see the module docstring)."""
    rotor_table = _get(config, "rotor", "model file")
    material = _build("rotor.material", Material, dict(_get(rotor_table, "material", "rotor")))
    shaft = _build("rotor", Shaft, {
        "nodes": _get(rotor_table, "nodes", "rotor"),
        "outer_diameters": _get(rotor_table, "outer_diameters", "rotor"),
        "inner_diameters": rotor_table.get("inner_diameters"),
        "material": material,
    })
    disks = [_build(f"rotor.disks[{i}]", Disk, d)
             for i, d in enumerate(rotor_table.get("disks", []))]
    unbalances = [_build(f"rotor.unbalances[{i}]", Unbalance, u)
                  for i, u in enumerate(rotor_table.get("unbalances", []))]
    rotor = _build("rotor", Rotor, {"shaft": shaft, "disks": disks, "unbalances": unbalances})

    bearing_tables = _get(config, "bearings", "model file")
    bearings, names = [], []
    for i, table in enumerate(bearing_tables):
        where = f"bearings[{i}]"
        films = {side: _build(f"{where}.{side}", Film, dict(_get(table, side, where)))
                 for side in ("inner", "outer")}
        bearings.append(_build(where, FloatingRingBearing, {
            "node": _get(table, "node", where), "ring_mass": _get(table, "ring_mass", where),
            "ring_inertia": _get(table, "ring_inertia", where), **films}))
        names.append(str(table.get("name", f"bearing{i}")))
    probes = dict(_get(config, "probes", "model file"))
    options = config.get("model", {})
    return _build("model", Turbocharger, {
        "rotor": rotor, "bearings": tuple(bearings), "bearing_names": tuple(names),
        "probe_nodes": tuple(int(n) for n in probes.values()), "probe_names": tuple(probes),
        "n_modes": int(options.get("n_modes", 8)), "gravity": float(options.get("gravity", 9.81)),
    })


def load_model(path) -> Turbocharger:
    """Read a model TOML file (see the module docstring)."""
    path = Path(path)
    try:
        config = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from error
    return model_from_dict(config)
