"""A user's turbocharger model from a TOML file (SI units throughout).

Layout (every key SI; see examples/turbocharger.toml and turbocharger_housing.toml)::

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

    [housing]                            # optional: the flexible housing, one of two forms
    # (a) built in: the beam-frame housing of rotorjax.model.housing_frame
    builtin = "passenger-car"            # the tuned preset (passenger_car_housing)
    params = { neck_width_x = 0.024, compressor_material = { E = 72e9, nu = 0.33, rho = 2700.0 } }
                                         # optional: fields of HousingFrameParams to override
    # (b) imported: mass and stiffness matrices of any FE program (rotorjax.io.fe_import)
    fe_file = "housing.npz"              # .npz, .mat or a .mtx stem, relative to this file
    index_base = 0                       # optional: 1 for MATLAB-style indices in the file
    shells = { compressor = "bore_compressor", turbine = "bore_turbine" }
                                         # bearing name -> node set, node or node list
    probes = { compressor = "probe_compressor", turbine = "probe_turbine" }
                                         # name -> node set of one node, or a node
    clamped = ["clamp"]                  # optional: node sets or node lists held fixed
    mounts = { inlet = { node = 12, stiffness = 1e9 } }   # optional: elastic mounts [N/m]
    sections = { compressor = ["compressor"], turbine = ["turbine"] }
                                         # optional: section -> probes, for the mode labels
    damping_ratio = 0.02                 # optional: modal damping of every mode
    # both forms, optional: the Craig-Bampton reduction (rotorjax.reduce_housing)
    cutoff_hz = 10500.0                  # keep the fixed-interface modes below this
    max_modes = 40                       # ... at most this many
    n_modes = 12                         # or exactly this many

The built-in housing has shells for the bearings ``compressor`` and ``turbine``; an
imported one needs a shell per bearing name, and sections ``compressor`` and
``turbine`` (by default the probes of those names) so that its modes can be labelled.
For form (b), ``cutoff_hz`` and ``max_modes`` also bound the reduction at the import
(``rotorjax.housing_from_fe``). The model's ``housing`` is the reduced housing, for
``rotorjax.run_up(model, coupling="coupled")``.

Errors name the missing, unknown or bad key.
"""

import dataclasses
import numbers
import tomllib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from rotorjax.model.disk import Disk, Unbalance
from rotorjax.model.films import Film
from rotorjax.model.floating_ring import FloatingRingBearing
from rotorjax.model.housing import (
    BEARINGS,
    DEFAULT_CUTOFF_HZ,
    DEFAULT_MAX_MODES,
    Housing,
    reduce_housing,
)
from rotorjax.model.materials import Material
from rotorjax.model.rotor import Rotor
from rotorjax.model.shaft import Shaft
from rotorjax.model.turbocharger import Turbocharger

TABLES = ("rotor", "bearings", "probes", "model", "housing")
BUILTIN_HOUSINGS = ("passenger-car",)
_REDUCTION_KEYS = ("cutoff_hz", "max_modes", "n_modes")
_BUILTIN_KEYS = ("builtin", "params", *_REDUCTION_KEYS)
_FE_KEYS = ("fe_file", "index_base", "shells", "probes", "clamped", "mounts", "sections",
            "damping_ratio", *_REDUCTION_KEYS)
LABEL_SECTIONS = ("compressor", "turbine")


class ConfigError(ValueError):
    """A model file that cannot be turned into a model; the message names the key."""


class ModelFile(NamedTuple):
    """What a model file describes.

    ``model``: the turbocharger, its ``housing`` the reduced housing (or None);
    ``housing``: the unreduced :class:`rotorjax.Housing` (mode labels and plots), or None;
    ``housing_mass_kg``: the total mass of the housing's full model, or None.
    """

    model: Turbocharger
    housing: Housing | None
    housing_mass_kg: float | None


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


def _table(value, where):
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: must be a table, got {value!r}")
    return value


def _only_keys(table, allowed, where):
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(allowed)}")


def _is_number(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _positive(value, where):
    if not _is_number(value) or not value > 0:
        raise ConfigError(f"{where}: must be a number > 0, got {value!r}")
    return float(value)


def _count(value, where):
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"{where}: must be an integer >= 0, got {value!r}")
    return value


def _node_spec(value, where, many=True):
    """A node set name, a node index or (``many``) a list of node indices."""
    if isinstance(value, str) or (isinstance(value, int) and not isinstance(value, bool)):
        return value
    if many and isinstance(value, list) and value and all(
            isinstance(v, int) and not isinstance(v, bool) for v in value):
        return value
    kinds = "a node set name, a node index or a list of node indices" if many else \
        "a node set name or a node index"
    raise ConfigError(f"{where}: must be {kinds}, got {value!r}")


# --- housing ----------------------------------------------------------------------------


def _frame_params(table):
    """``HousingFrameParams`` with the fields of ``table`` replaced (materials as tables)."""
    from rotorjax.model.housing_frame import HousingFrameParams

    defaults = HousingFrameParams()
    fields = [f.name for f in dataclasses.fields(HousingFrameParams)]
    _only_keys(table, fields, "housing.params")
    values = {}
    for name, value in table.items():
        where = f"housing.params.{name}"
        default = getattr(defaults, name)
        if isinstance(default, Material):
            values[name] = _build(where, Material, dict(_table(value, where)))
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: must be true or false, got {value!r}")
            values[name] = value
        else:
            array = np.asarray(value, dtype=object)
            if array.shape != np.shape(default) or not all(_is_number(v) for v in array.flat):
                shape = "a number" if np.ndim(default) == 0 else \
                    f"a list of {np.size(default)} numbers"
                raise ConfigError(f"{where}: must be {shape}, got {value!r}")
            values[name] = np.asarray(value, dtype=float)
    return _build("housing.params", HousingFrameParams, values)


def _builtin_housing(table):
    from rotorjax.model.housing_frame import build_housing_frame, housing_frame_mass

    name = table["builtin"]
    if name not in BUILTIN_HOUSINGS:
        raise ConfigError(f"housing.builtin: unknown housing {name!r}; choose from "
                          f"{', '.join(BUILTIN_HOUSINGS)}")
    params = _frame_params(_table(table.get("params", {}), "housing.params"))
    return build_housing_frame(params), float(housing_frame_mass(params))


def fe_model_mass(model) -> float:
    """Total mass [kg] of an FE model: ``r^T M r`` for the unit rigid translation along x.

    ``r`` is 1 on every node's x DOF and 0 elsewhere; its kinetic energy
    ``r^T M r / 2`` is half the total mass for any consistent or lumped mass matrix.
    """
    x_dofs = model.node_dofs[:, 0]
    r = np.zeros(model.n_dof)
    r[x_dofs[x_dofs >= 0]] = 1.0
    return float(r @ (model.M @ r))


def _read_fe(table, folder):
    from rotorjax.io.fe_import import read_fe_model

    file = table["fe_file"]
    if not isinstance(file, str):
        raise ConfigError(f"housing.fe_file: must be a file name, got {file!r}")
    path = Path(folder) / file
    index_base = table.get("index_base")
    if index_base is not None:
        _count(index_base, "housing.index_base")
    try:
        return read_fe_model(path, index_base=index_base)
    except (OSError, ValueError, KeyError) as error:
        raise ConfigError(f"housing.fe_file: cannot read {path}: {error}") from error


def _fe_options(table, bearing_names):
    """The keyword arguments of ``housing_from_fe`` from the ``[housing]`` table."""
    shells = _table(_get(table, "shells", "housing"), "housing.shells")
    _only_keys(shells, bearing_names, "housing.shells")
    missing = [b for b in bearing_names if b not in shells]
    if missing:
        raise ConfigError(f"housing.shells: no interface for the bearings {missing}")
    probes = _table(table.get("probes", {}), "housing.probes")
    mounts = {}
    for name, mount in _table(table.get("mounts", {}), "housing.mounts").items():
        where = f"housing.mounts.{name}"
        mount = _table(mount, where)
        _only_keys(mount, ("node", "stiffness"), where)
        mounts[name] = (_node_spec(_get(mount, "node", where), f"{where}.node", many=False),
                        _positive(_get(mount, "stiffness", where), f"{where}.stiffness"))
    clamped = table.get("clamped", [])
    if not isinstance(clamped, list):
        raise ConfigError(f"housing.clamped: must be a list of node sets, got {clamped!r}")
    sections = None
    if "sections" in table:
        sections = {}
        for name, members in _table(table["sections"], "housing.sections").items():
            if not isinstance(members, list) or any(m not in probes for m in members):
                raise ConfigError(f"housing.sections.{name}: must be a list of probe names "
                                  f"({', '.join(probes)}), got {members!r}")
            sections[name] = tuple(members)
    labelled = sections if sections is not None else {s: s for s in LABEL_SECTIONS if s in probes}
    missing = [s for s in LABEL_SECTIONS if s not in labelled]
    if missing:
        raise ConfigError(f"housing.sections: no sections {missing} to label the housing modes "
                          "by (name probes so, or give sections)")
    options = {
        "shells": {b: _node_spec(v, f"housing.shells.{b}") for b, v in shells.items()},
        "probes": {p: _node_spec(v, f"housing.probes.{p}", many=False)
                   for p, v in probes.items()},
        "clamped": tuple(_node_spec(c, f"housing.clamped[{i}]") for i, c in enumerate(clamped)),
        "mounts": mounts,
        "sections": sections,
        "bearing_names": tuple(bearing_names),
    }
    if "damping_ratio" in table:
        ratio = table["damping_ratio"]
        if not _is_number(ratio) or ratio < 0:
            raise ConfigError(f"housing.damping_ratio: must be a number >= 0, got {ratio!r}")
        options["damping_ratio"] = float(ratio)
    return options


def _reduction_options(table):
    return {
        "cutoff_hz": _positive(table.get("cutoff_hz", DEFAULT_CUTOFF_HZ), "housing.cutoff_hz"),
        "max_modes": _count(table.get("max_modes", DEFAULT_MAX_MODES), "housing.max_modes"),
        "n_modes": None if "n_modes" not in table else _count(table["n_modes"],
                                                                "housing.n_modes"),
    }


def housing_from_dict(table: dict, bearing_names, folder=".") -> tuple[Housing, float, dict]:
    """``(housing, mass_kg, reduction options)`` of a ``[housing]`` table (module docstring).

    ``bearing_names``: the model's bearings, which the housing's shells must match;
    ``folder``: where a relative ``fe_file`` lies.
    """
    table = _table(table, "housing")
    if ("builtin" in table) == ("fe_file" in table):
        raise ConfigError("housing: give exactly one of 'builtin' (a built-in housing) or "
                          "'fe_file' (imported FE matrices)")
    builtin = "builtin" in table
    _only_keys(table, _BUILTIN_KEYS if builtin else _FE_KEYS, "housing")
    reduction = _reduction_options(table)
    if builtin:
        if tuple(bearing_names) != BEARINGS:
            raise ConfigError(f"housing.builtin: its shells carry the bearings {BEARINGS}, "
                              f"the model has {tuple(bearing_names)}")
        return (*_builtin_housing(table), reduction)
    from rotorjax.io.fe_import import housing_from_fe

    options = _fe_options(table, bearing_names)
    fe = _read_fe(table, folder)
    housing = _build("housing", housing_from_fe, {
        "model": fe, **options, "cutoff_hz": reduction["cutoff_hz"],
        "max_modes": reduction["max_modes"]})
    return housing, fe_model_mass(fe), reduction


# --- the model --------------------------------------------------------------------------


def model_file_from_dict(config: dict, folder=".") -> ModelFile:
    """Build the :class:`ModelFile` of the parsed TOML tables (see the module docstring).

    ``folder``: where relative file names (``housing.fe_file``) are resolved.
    """
    unknown = [k for k in config if k not in TABLES]
    if unknown:
        raise ConfigError(f"model file: unknown table {unknown[0]!r}; tables: {', '.join(TABLES)}")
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
    housing = mass = reduced = None
    if "housing" in config:
        housing, mass, reduction = housing_from_dict(config["housing"], names, folder)
        reduced = _build("housing", reduce_housing, {"housing": housing, **reduction})
    model = _build("model", Turbocharger, {
        "rotor": rotor, "bearings": tuple(bearings), "bearing_names": tuple(names),
        "probe_nodes": tuple(int(n) for n in probes.values()), "probe_names": tuple(probes),
        "n_modes": int(options.get("n_modes", 8)), "gravity": float(options.get("gravity", 9.81)),
        "housing": reduced,
    })
    return ModelFile(model, housing, mass)


def model_from_dict(config: dict, folder=".") -> Turbocharger:
    """Build a :class:`Turbocharger` from the parsed TOML tables (see the module docstring)."""
    return model_file_from_dict(config, folder).model


def load_model_file(path) -> ModelFile:
    """Read a model TOML file (see the module docstring); relative paths start at its folder."""
    path = Path(path)
    try:
        config = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from error
    return model_file_from_dict(config, path.parent)


def load_model(path) -> Turbocharger:
    """Read a model TOML file (see the module docstring)."""
    return load_model_file(path).model
