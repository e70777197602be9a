"""Tuning the beam-frame housing to target eigenfrequencies and a nodal point.

:func:`tune_housing_frame` solved the defaults of
:class:`rotorjax.model.housing_frame.HousingFrameParams` for the paper's three housing
eigenfrequencies (Mode-in I, Mode-in II, Mode-out I) and the Mode-out I nodal point at
the turbine-side bearing. A square Newton (Gauss-Newton) iteration in log parameters
with the exact Jacobian; it is written out rather than handed to optimistix because the
equations change between iterations: the modes are re-identified (followed by their
shapes) and the nodal point's axis segment is re-chosen at each iterate.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_mode_shapes, most_similar_modes
from rotorjax.model.housing_frame import AXIS_NODES, HousingFrameParams, build_housing_frame

TARGET_MODES = ("Mode-in I", "Mode-in II", "Mode-out I")
TARGET_FREQUENCIES_HZ = (371.0, 526.0, 917.0)
TARGET_NODE_Z = 0.080  # Mode-out I nodal point: the turbine-side bearing
TUNED_PARAMETERS = ("neck_width_x", "outlet_wall", "turbine_added_inertia", "leg_thickness_y")


def axis_profile(housing, shapes, axis=0):
    """``(z, u)``: z of the axis nodes and their displacement along ``axis`` per mode."""
    geometry = housing.geometry
    moves = geometry.translations(shapes)
    return geometry.nodes[np.asarray(AXIS_NODES), 2], moves[np.asarray(AXIS_NODES), axis]


def nodal_points(housing, shape, axis=0):
    """z positions where one mode's axis displacement along ``axis`` changes sign."""
    z, u = (np.asarray(a) for a in axis_profile(housing, shape[:, None], axis))
    u = u[:, 0]
    crossings = np.nonzero(u[:-1] * u[1:] < 0)[0]
    return z[crossings] + (z[crossings + 1] - z[crossings]) * u[crossings] / (
        u[crossings] - u[crossings + 1])


def _interpolated_node(z, u, segment):
    a, b = u[segment], u[segment + 1]
    return z[segment] + (z[segment + 1] - z[segment]) * a / (a - b)


def tune_housing_frame(params: HousingFrameParams, names=TUNED_PARAMETERS,
                       targets_hz=TARGET_FREQUENCIES_HZ, node_z=TARGET_NODE_Z,
                       tol=1e-9, max_iter=50):
    """Solve ``names`` (float leaves of ``params``) for the target modes.

    Unknowns: the logarithms of the parameters ``names``; equations: the undamped
    frequencies of Mode-in I, Mode-in II, Mode-out I equal ``targets_hz``, and
    Mode-out I's nodal point on the axis is at ``node_z`` (omit it with
    ``node_z=None`` and three names). Gauss-Newton on the log residuals with the
    exact Jacobian (``jax.jacfwd`` through the assembly and the gap-safe ``eigh``);
    the modes are found by their labels (:func:`rotorjax.model.housing.label_mode_shapes`)
    at the start and followed (:func:`rotorjax.model.housing.most_similar_modes`), so
    a crossing with a torsional mode does not swap them. Steps are limited to 10 %
    in each parameter. The loop is written out rather than an optimistix solve because
    the equations change between iterations: which eigenvalue is Mode-out I (and which
    segment holds its node) is decided again on the host after every step. Returns the
    tuned parameters. The defaults of
    :class:`HousingFrameParams` came from this function started from a hand-chosen
    design, converging in a few iterations.
    """
    targets = np.asarray([*targets_hz, *(() if node_z is None else (node_z,))], dtype=float)
    if len(names) != len(targets):
        raise ValueError(f"tune_housing_frame: {len(names)} parameters for {len(targets)} "
                         "equations")

    def with_values(log_values):
        values = [jnp.exp(v) for v in log_values]
        return eqx.tree_at(lambda p: [getattr(p, n) for n in names], params, values)

    def equations(log_values, modes, segment):
        housing = build_housing_frame(with_values(log_values))
        omega, shapes = undamped_modes(housing.M, housing.K)
        result = [omega[k] / (2.0 * jnp.pi) for k in modes]
        if node_z is not None:
            z, u = axis_profile(housing, shapes[:, modes[2]][:, None])
            result.append(_interpolated_node(z, u[:, 0], segment))
        return jnp.stack(result)

    values_and_jacobian = jax.jit(lambda x, modes, segment: (
        equations(x, modes, segment), jax.jacfwd(equations)(x, modes, segment)),
        static_argnums=(1, 2))
    x = np.log([float(getattr(params, n)) for n in names])
    previous = None
    for _ in range(max_iter):
        housing = build_housing_frame(with_values(x))
        omega, shapes = (np.asarray(a) for a in undamped_modes(housing.M, housing.K))
        freqs = omega / (2.0 * np.pi)
        if previous is None:
            labels = label_mode_shapes(housing, freqs, shapes)
            modes = tuple(labels.index(name) for name in TARGET_MODES)
        else:
            modes = tuple(int(k) for k in most_similar_modes(np.asarray(housing.M), previous,
                                                              shapes))
        previous = shapes[:, modes]
        segment = 0
        if node_z is not None:
            z, u = axis_profile(housing, previous[:, 2:3])
            z, u = np.asarray(z), np.asarray(u)[:, 0]
            changes = np.nonzero(u[:-1] * u[1:] <= 0)[0]
            if not changes.size:
                raise ValueError("tune_housing_frame: Mode-out I has no nodal point on the axis")
            segment = int(changes[np.argmin(np.abs(z[changes] - node_z))])
        values, jacobian = (np.asarray(a) for a in values_and_jacobian(x, modes, segment))
        residual = np.log(values / targets)
        if np.max(np.abs(residual)) < tol:
            break
        jacobian = jacobian / values[:, None]
        x = x - np.clip(np.linalg.solve(jacobian, residual), -0.1, 0.1)
    else:
        raise ValueError(f"tune_housing_frame did not converge in {max_iter} iterations "
                         f"(residuals {residual})")
    return eqx.tree_at(lambda p: [getattr(p, n) for n in names], params,
                       [float(np.exp(v)) for v in x])
