"""The run-up equations of motion as an ODE in independent coordinates.

``build_system(model)`` turns a :class:`rotorjax.Turbocharger` into a
:class:`RunUpSystem`: the Craig-Bampton-reduced rotor (interface = the journal nodes'
x, y, so the journal displacements are states themselves), the rings, and optionally
the reduced housing, with every constant matrix precomputed. Its
``vector_field(t, x, profile)`` is the right-hand side that diffrax integrates; no
constraint equation is left (the paper's index-2 DAE becomes an ODE because the
bearing couplings are force elements and the reduced bases are independent).

Equations (SI; see docs/conventions.md and docs/numerics.md):

    rotor:    M q'' + (C + Omega G) q' + (K + Omega' K_acc) q
                  = f_unbalance(t) + f_gravity + J^T F_inner,journal
    ring i:   m_R r_R'' = F_outer,ring - F_inner,journal - m_R g e_y
              I_R w_R'  = T_ring (inner-film drag + outer-film brake)
    housing:  M_h q_h'' + C_h q_h' + K_h q_h = S^T F_shell        (coupled only)

with J the rows of the reduction basis at the journals and S the rows of the housing
basis at the bearing shells.

The hot path: every linear operation on the state is folded, at build time, into one
matrix per subsystem acting on the scaled state (see rotorjax.dynamics.state), so
an evaluation of the right-hand side is two small matrix products plus the film
kernel. The unbalance force is linear in ``(cos phi, sin phi)``:
``f(phi, W, W') = (W^2 cos phi + W' sin phi) f(0, 1, 0) + (W^2 sin phi - W' cos phi)
f(pi/2, 1, 0)``, so two reduced force vectors carry it exactly (from
``f = U (W^2 (cos a, sin a) + W' (sin a, -cos a))``, ``a = phi + phase``, minus the
unbalance mass times its acceleration, rotorjax.model.disk, expanded with the angle
sums of ``a``).
"""

import dataclasses
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
from jaxtyping import Array, Float

from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.film_bank import KERNEL_INPUTS, KERNEL_OUTPUTS, FilmBank
from rotorjax.dynamics.row_blocks import RowBlocks, nonzero_pattern, runs, take_runs
from rotorjax.dynamics.state import StateLayout
from rotorjax.reduction.craig_bampton import craig_bampton

OMEGA_REF = 2.0 * np.pi * 1000.0  # [rad/s] velocity scale of the state (1 kHz whirl)


def _rows(dof_names, T, node, axes=("x", "y")):
    index = {name: i for i, name in enumerate(dof_names)}
    missing = [f"{a}{node}" for a in axes if f"{a}{node}" not in index]
    if missing:
        raise ValueError(f"node {node} has no DOFs {missing} in the rotor model")
    return jnp.stack([T[index[f"{a}{node}"]] for a in axes])


def _stack_tree(items):
    """Stack a list of equal-structure pytrees along a new leading axis."""
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *items)


FILM_OUTPUTS = 7
"""Outputs of one bearing's films: force on the journal (2) [N], on the ring (2), ring
torque (1) [N m], force on the shell (2)."""


def unbalance_coefficients(omega, domega, angle):
    """Weights of the two basis unbalance forces ``f(0, 1, 0)`` and ``f(pi/2, 1, 0)``.

    The unbalance force is linear in ``(cos phi, sin phi)`` (module docstring):
    ``f(phi, W, W') = c_0 f(0, 1, 0) + c_1 f(pi/2, 1, 0)``.
    """
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([omega**2 * c + domega * s, omega**2 * s - domega * c])


class ProductPatterns(NamedTuple):
    """Zero patterns of the folded matrices a step multiplies with
    (:mod:`rotorjax.dynamics.row_blocks`; static): ``stacked``, of the stacked products
    matrix (:meth:`RunUpSystem._state_products`); ``outputs``, of ``Q`` (the film outputs'
    rates); ``input_columns``, the state columns that ``P`` uses (the film inputs);
    ``output_columns``, the film outputs that ``Q`` uses. The Jacobian's film term
    ``Q blockdiag(dG/dZ) P`` is formed over those columns only."""

    stacked: RowBlocks
    outputs: RowBlocks
    input_columns: tuple[int, ...]
    output_columns: tuple[int, ...]


class PreparedProducts(eqx.Module):
    """The loop-invariant blocks of a solve's products (:meth:`RunUpSystem.prepared`):
    the :class:`ProductPatterns` blocks of the stacked matrix and of ``Q``, ``P`` on its
    input columns and the force rows of ``Q`` on its output columns."""

    stacked: tuple
    outputs: tuple
    inputs_used: Float[Array, "nf6 c"]
    force_outputs_used: Float[Array, "m k"]


class RunUpSystem(eqx.Module):
    """Everything the right-hand side needs, precomputed; a pytree of arrays.

    The right-hand side is affine in the state apart from the films::

        dx/dt = (A_0 + W' A_1 + W A_2) x + F_0 + F_u u(t) + Q vec G(Z),
        Z = P x + p W,

    with ``G`` the batched film kernel (:class:`rotorjax.dynamics.film_bank.FilmBank`)
    of the ``(n_films, 6)`` kernel inputs ``Z``, ``u`` the two unbalance weights
    (:func:`unbalance_coefficients`) and ``W`` the rotor speed. Every matrix is taken at
    build time, exactly (forward-mode derivatives of linear maps), from the readable
    form of the equations (:meth:`assemble`, :meth:`bearing_outputs`,
    :meth:`film_kernel_inputs`). The Jacobian is then
    ``A(t) + Q blockdiag(dG/dZ) P``: six tangents through the film batch instead of one
    per state through the whole right-hand side (:meth:`linearise`).
    """

    layout: StateLayout
    rotor_dynamics: Float[Array, "n m"]
    """dv/dt = rotor_dynamics @ [z, W' z, v, W v, F_journal, a_unb, b_unb] + rotor_constant."""
    rotor_constant: Float[Array, " n"]
    journal_map: Float[Array, "nb2 n"]  # journal position [m] = journal_map @ z
    probe_map: Float[Array, "np2 n"]  # probe position [m] = probe_map @ z
    rotor_basis: Float[Array, "n_full n"]  # full rotor DOFs [m, rad] = rotor_basis @ z
    bearings: tuple
    length_scale: Float[Array, ""]
    gravity: Float[Array, ""]
    housing_dynamics: Float[Array, "nh k"] | None
    """dv_h/dt = housing_dynamics @ [z_h, v_h, F_shell] (coupled runs only)."""
    shell_map: Float[Array, "nb2 nh"] | None  # shell position [m] = shell_map @ z_h
    housing_probe_map: Float[Array, "np3 nh"] | None  # housing probe position [m] (x, y, z)
    housing_modal: bool = eqx.field(static=True, default=False)
    """Coupled: the housing states are its modal coordinates (``M = I``, diagonal ``K`` and
    ``C``; :func:`_housing_coordinates`)."""
    # The folded form (class docstring), filled by build_system from `assemble`.
    film_bank: FilmBank | None = None
    linear_matrices: Float[Array, "3 N N"] | None = None  # A_0, A_1 (x W'), A_2 (x W)
    kernel_input_map: Float[Array, "nf6 N"] | None = None  # P
    kernel_input_speed: Float[Array, " nf6"] | None = None  # p (coefficient of W)
    kernel_output_map: Float[Array, "N nf4"] | None = None  # Q
    constant_forcing: Float[Array, " N"] | None = None  # F_0
    unbalance_forcing: Float[Array, "N 2"] | None = None  # F_u
    prepared_products: "PreparedProducts | None" = None
    """The blocks of the matrices a step multiplies with (:class:`PreparedProducts`),
    filled by :meth:`prepared` for a solve."""
    product_patterns: "ProductPatterns | None" = eqx.field(static=True, default=None)
    """The zero patterns of those matrices (:class:`ProductPatterns`), found by
    :func:`with_product_patterns` where the matrices are concrete (``build_system``);
    None: dense products."""

    # -- state -> physical quantities ---------------------------------------------
    def physical(self, x):
        """Positions [m], velocities [m/s] and spins [rad/s] from the scaled state ``x``."""
        b = self.layout.split(x)
        nb = self.layout.n_bearings
        L, w0 = self.length_scale, OMEGA_REF
        out = {
            "journal_pos": (self.journal_map @ b["z_rotor"]).reshape(nb, 2),
            "journal_vel": w0 * (self.journal_map @ b["v_rotor"]).reshape(nb, 2),
            "ring_pos": L * b["z_ring"],
            "ring_vel": L * w0 * b["v_ring"],
            "ring_spin": w0 * b["w_ring"],
        }
        if self.layout.n_housing:
            out["shell_pos"] = (self.shell_map @ b["z_housing"]).reshape(nb, 2)
            out["shell_vel"] = w0 * (self.shell_map @ b["v_housing"]).reshape(nb, 2)
        else:
            out["shell_pos"] = out["shell_vel"] = jnp.zeros((nb, 2))
        return out

    def bearing_forces(self, t, x, profile):
        """Film forces of every bearing at (t, x): a BearingForces with a leading bearing axis."""
        p = self.physical(x)
        omega = profile.omega(t)
        results = [
            bearing.forces(p["journal_pos"][i], p["journal_vel"][i], omega,
                           p["ring_pos"][i], p["ring_vel"][i], p["ring_spin"][i],
                           p["shell_pos"][i], p["shell_vel"][i])
            for i, bearing in enumerate(self.bearings)
        ]
        return p, _stack_tree(results)

    def film_kernel_inputs(self, x, omega):
        """``(n_films, 6)`` kernel inputs of every film (rotorjax.dynamics.film_bank), films
        ordered inner, outer of bearing 0, then of bearing 1, ...: readable form."""
        if self.kernel_input_map is not None:
            return self._kernel_inputs(self.kernel_input_map @ x, omega)
        p = self.physical(x)
        rows = []
        for i, bearing in enumerate(self.bearings):
            spin = 0.0 * p["ring_spin"][i] if bearing.semi_floating else p["ring_spin"][i]
            for film, a, b, w_a, w_b in (
                (bearing.inner, "journal", "ring", omega, spin),
                (bearing.outer, "ring", "shell", spin, 0.0 * spin),
            ):
                offset = (p[f"{a}_pos"][i] - p[f"{b}_pos"][i]) / film.clearance
                rate = (p[f"{a}_vel"][i] - p[f"{b}_vel"][i]) / film.clearance
                rows.append(jnp.stack([offset[0], offset[1], rate[0], rate[1],
                                       w_a + 0.0 * spin, w_b]))
        return jnp.stack(rows)

    def eccentricities(self, x):
        """``(inner, outer)`` true film eccentricities of every bearing (no film forces)."""
        Z = self.film_kernel_inputs(x, 0.0)
        eps = jnp.sqrt(Z[:, 0] ** 2 + Z[:, 1] ** 2)
        return eps[0::2], eps[1::2]

    # -- the equations, readable (used at build time to fold them) -----------------------
    def assemble(self, x, outputs, omega, domega, unbalance):
        """dx/dt from the state, the film outputs, the speed, its rate and the unbalance
        weights: the equations of the module docstring, affine in ``x`` and ``outputs``."""
        b = self.layout.split(x)
        z, v = b["z_rotor"], b["v_rotor"]
        rotor_inputs = jnp.concatenate(
            [z, domega * z, v, omega * v, outputs[:, 0:2].reshape(-1), unbalance])
        dv = self.rotor_dynamics @ rotor_inputs + self.rotor_constant

        masses = jnp.stack([bearing.ring_mass for bearing in self.bearings])
        inertias = jnp.stack([bearing.ring_inertia for bearing in self.bearings])
        weight = jnp.stack([jnp.zeros_like(masses), -self.gravity * masses], axis=-1)
        ring_acc = (outputs[:, 2:4] + weight) / masses[:, None]
        locked = np.array([bearing.semi_floating for bearing in self.bearings])
        ring_spin_acc = jnp.where(locked, 0.0, outputs[:, 4] / inertias)

        L, w0 = self.length_scale, OMEGA_REF
        parts = [
            w0 * v,
            dv,
            w0 * b["v_ring"].reshape(-1),
            ring_acc.reshape(-1) / (L * w0),
            ring_spin_acc / w0,
        ]
        if self.layout.n_housing:
            housing_inputs = jnp.concatenate(
                [b["z_housing"], b["v_housing"], outputs[:, 5:7].reshape(-1)])
            parts += [w0 * b["v_housing"], self.housing_dynamics @ housing_inputs]
        return jnp.concatenate(parts)

    @staticmethod
    def bearing_outputs(kernel_outputs):
        """``(n_bearings, FILM_OUTPUTS)`` from the ``(n_films, 4)`` film kernel outputs, as
        :meth:`rotorjax.FloatingRingBearing.forces` combines its two films."""
        inner, outer = kernel_outputs[0::2], kernel_outputs[1::2]
        return jnp.concatenate([inner[:, :2], outer[:, :2] - inner[:, :2],
                                (inner[:, 3] + outer[:, 2])[:, None], -outer[:, :2]], axis=1)

    def folded(self):
        """This system with the matrices of the folded form (class docstring) filled in:
        forward-mode derivatives of the linear maps of :meth:`assemble`,
        :meth:`bearing_outputs` and :meth:`film_kernel_inputs` (exact)."""
        n, nb = self.layout.size, self.layout.n_bearings
        x0, k0, u0 = jnp.zeros(n), jnp.zeros((2 * nb, KERNEL_OUTPUTS)), jnp.zeros(2)

        def rhs(x, kernel_outputs, omega, domega, unbalance):
            return self.assemble(x, self.bearing_outputs(kernel_outputs), omega, domega,
                                 unbalance)

        def in_state(omega, domega):
            return jax.jacfwd(lambda x: rhs(x, k0, omega, domega, u0))(x0)

        A0 = in_state(0.0, 0.0)
        linear = jnp.stack([A0, in_state(0.0, 1.0) - A0, in_state(1.0, 0.0) - A0])
        output_map = jax.jacfwd(lambda k: rhs(x0, k, 0.0, 0.0, u0))(k0).reshape(n, -1)
        input_map = jax.jacfwd(lambda x: self.film_kernel_inputs(x, 0.0))(x0).reshape(-1, n)
        input_speed = jax.jacfwd(lambda w: self.film_kernel_inputs(x0, w))(0.0).reshape(-1)
        films = [f for b in self.bearings for f in (b.inner, b.outer)]
        constant = rhs(x0, k0, 0.0, 0.0, u0)
        unbalance = jax.jacfwd(lambda u: rhs(x0, k0, 0.0, 0.0, u))(u0)
        return eqx.tree_at(
            lambda s: (s.film_bank, s.linear_matrices, s.kernel_input_map,
                       s.kernel_input_speed, s.kernel_output_map, s.constant_forcing,
                       s.unbalance_forcing),
            self,
            (FilmBank.of(films), linear, input_map, input_speed, output_map, constant,
             unbalance),
            is_leaf=lambda leaf: leaf is None)

    # -- the right-hand side --------------------------------------------------------
    def _drive(self, t, profile):
        """``(W, W', u)`` at time t: speed, its rate and the unbalance weights."""
        omega, domega = profile.omega(t), profile.domega(t)
        return omega, domega, unbalance_coefficients(omega, domega, profile.angle(t))

    def _speed_rows(self):
        """The rows where ``A_1`` and ``A_2`` (and ``F_u``) may be nonzero: the rotor
        accelerations, the only equations the speed, its rate and the unbalance enter
        (:meth:`assemble`; tests/test_folded_system.py checks it)."""
        return self.layout.slices()["v_rotor"]

    def _force_rows(self):
        """The rows where ``Q`` may be nonzero: every row but the kinematic ones (film
        forces and torques enter accelerations only; tests/test_folded_system.py)."""
        return np.setdiff1d(np.arange(self.layout.size), self.layout.kinematic_pairs()[0])

    def _affine(self, drive, products):
        """The affine part of the right-hand side from ``products`` = ``(A_0 x, A_1 x,
        A_2 x)``, the last two on the speed rows only (:meth:`_state_products`)."""
        omega, domega, unbalance = drive
        speed = domega * products[1] + omega * products[2]
        return (_add_rows(products[0], self._speed_rows(), speed)
                + self.constant_forcing + self.unbalance_forcing @ unbalance)

    def _kernel_inputs(self, film_inputs, omega):
        """``(n_films, 6)`` kernel inputs ``Z = P x + p W`` from ``P x``."""
        return (film_inputs + self.kernel_input_speed * omega).reshape(-1, KERNEL_INPUTS)

    def _state_products(self, x, omega):
        """``((A_0 x, A_1 x, A_2 x), Z)`` from one product over the rows that can be
        nonzero: ``A_0`` on the force rows (its kinematic rows are exactly
        ``omega_ref x_v``, taken as that), ``A_1`` and ``A_2`` on the speed rows only
        (:meth:`_speed_rows`, :meth:`_force_rows`), by the blocks of its zero pattern
        (:class:`ProductPatterns`). A compiled step costs per operation and per
        multiply-add, and the blocks are loop-invariant: :meth:`prepared` forms them once,
        outside the solver's loop."""
        speed, force = self._speed_rows(), self._force_rows()
        z_index, v_index = self.layout.kinematic_pairs()
        products = self._patterns().stacked.matvec(self._products().stacked, x)
        m, k = force.size, speed.stop - speed.start
        kinematic = OMEGA_REF * take_runs(x, np.asarray(v_index))
        back = np.argsort(np.concatenate([force, np.asarray(z_index, dtype=int)]))
        a0x = take_runs(jnp.concatenate([products[:m], kinematic]), back)
        linear = (a0x, products[m:m + k], products[m + k:m + 2 * k])
        return linear, self._kernel_inputs(products[m + 2 * k:], omega)

    def _stacked_products(self):
        """The matrix of :meth:`_state_products`: rows of ``A_0``, ``A_1``, ``A_2`` and ``P``."""
        speed, force, A = self._speed_rows(), self._force_rows(), self.linear_matrices
        return jnp.concatenate([take_runs(A[0], force), A[1, speed], A[2, speed],
                                self.kernel_input_map])

    def _patterns(self):
        """The :class:`ProductPatterns` of this system, dense where none was found."""
        if self.product_patterns is not None:
            return self.product_patterns
        n, inputs = self.layout.size, self.kernel_input_map.shape[0]
        speed = self._speed_rows()
        rows = self._force_rows().size + 2 * (speed.stop - speed.start) + inputs
        outputs = self.kernel_output_map.shape[1]
        return ProductPatterns(RowBlocks.dense((rows, n)), RowBlocks.dense((n, outputs)),
                               tuple(range(n)), tuple(range(outputs)))

    def _products(self):
        """The :class:`PreparedProducts` (formed here where :meth:`prepared` has not)."""
        if self.prepared_products is not None:
            return self.prepared_products
        patterns = self._patterns()
        Q = self.kernel_output_map
        return PreparedProducts(
            stacked=patterns.stacked.blocks(self._stacked_products()),
            outputs=patterns.outputs.blocks(Q),
            inputs_used=take_runs(self.kernel_input_map, patterns.input_columns, axis=1),
            force_outputs_used=take_runs(take_runs(Q, self._force_rows()),
                                         patterns.output_columns, axis=1))

    def prepared(self):
        """This system with its loop-invariant product blocks formed
        (``prepared_products``), for a solve: the same field, but the stacking and the
        blocks happen once, outside the step loop. Under reverse mode each stage of each
        step then adds one cotangent to those blocks, where it added a padded cotangent
        to each matrix they were taken from (measured: docs/gradients.md, "Costs")."""
        return eqx.tree_at(lambda s: s.prepared_products, self, self._products(),
                           is_leaf=lambda leaf: leaf is None)

    def housing_structure(self):
        """``(input_map, velocity_diagonal, position_diagonal)`` of a modal housing's
        velocity rows (None otherwise): ``dv_h/dt = diag(d_z) z_h + diag(d_v) v_h +
        input_map F_shell`` (:meth:`assemble`), so the Jacobian's rows ``v_h`` are those
        diagonals plus ``input_map`` times the shell forces' slopes
        (:class:`rotorjax.dynamics.rosenbrock.DiagonalSubsystem`)."""
        if not (self.layout.n_housing and self.housing_modal):
            return None
        n = self.layout.n_housing
        blocks = self.housing_dynamics
        return (blocks[:, 2 * n:], jnp.diagonal(blocks[:, n:2 * n]),
                jnp.diagonal(blocks[:, :n]))

    def vector_field(self, t, x, profile):
        drive = self._drive(t, profile)
        linear, Z = self._state_products(x, drive[0])
        outputs = self.film_bank.outputs(Z)
        return self._affine(drive, linear) + self._output_product(outputs.reshape(-1))

    def _output_product(self, kernel_outputs):
        """``Q @ kernel_outputs`` by the blocks of Q's zero pattern."""
        return self._patterns().outputs.matvec(self._products().outputs, kernel_outputs)

    def linearise(self, t, x, profile):
        """``(f, df/dx, df/dt)`` at (t, x): the right-hand side, its Jacobian and its time
        derivative, with the film kernel differentiated alone (class docstring).

        Products run over the rows that can be nonzero only: ``A_1``, ``A_2`` on the speed
        rows, ``Q blockdiag(dG/dZ) P`` on the force rows (:meth:`_speed_rows`,
        :meth:`_force_rows`; decided by the layout, so also under ``jit`` and ``vmap``).
        """
        drive, drive_rate = jax.jvp(lambda s: self._drive(s, profile), (t,), (1.0,))
        (omega, domega, _), (omega_rate, domega_rate, unbalance_rate) = drive, drive_rate
        linear, Z = self._state_products(x, omega)
        outputs, slopes = self.film_bank.outputs_and_slopes(Z)
        A, patterns, products = self.linear_matrices, self._patterns(), self._products()
        n, n_films = x.shape[-1], slopes.shape[0]
        speed, force = self._speed_rows(), self._force_rows()
        # Q blockdiag(dG/dZ) P on the force rows, over the state columns P uses and the
        # film outputs Q uses: blockdiag(dG/dZ) P as one batched product over the films,
        # then one product with those rows and columns of Q.
        columns = patterns.input_columns
        GP = jnp.einsum("fok,fkn->fon", slopes,
                        products.inputs_used.reshape(n_films, KERNEL_INPUTS, len(columns)))
        QGP = products.force_outputs_used @ take_runs(GP.reshape(-1, len(columns)),
                                                      patterns.output_columns)
        Gp = jnp.einsum("fok,fk->fo", slopes,
                        self.kernel_input_speed.reshape(n_films, KERNEL_INPUTS))
        f = self._affine(drive, linear) + self._output_product(outputs.reshape(-1))
        jacobian = _add_rows(_add_rows(A[0], speed, domega * A[1, speed] + omega * A[2, speed]),
                             force, _spread_columns(QGP, columns, n))
        dfdt = (_add_rows(omega_rate * self._output_product(Gp.reshape(-1)), speed,
                          domega_rate * linear[1] + omega_rate * linear[2])
                + self.unbalance_forcing @ unbalance_rate)
        return f, jacobian, dfdt

    # -- sampled output channels (docs/results.md) ------------------------------------
    def channels(self, t, x, profile):
        p, forces = self.bearing_forces(t, x, profile)
        nprobe = self.probe_map.shape[0] // 2
        return {
            "speed_hz": profile.speed_hz(t),
            "rotation_angle": profile.angle(t),
            "probe_disp": (self.probe_map @ self.layout.split(x)["z_rotor"]).reshape(nprobe, 2),
            "journal_disp": p["journal_pos"],
            "ring_disp": p["ring_pos"],
            "shell_disp": p["shell_pos"],
            "ring_speed_hz": p["ring_spin"] / (2.0 * np.pi),
            "eccentricity_inner": forces.eccentricity_inner,
            "eccentricity_outer": forces.eccentricity_outer,
            "shell_force": forces.on_shell,
            "housing_probe_disp": self.housing_probe_disp(x),
        }

    def housing_probe_disp(self, x):
        """``(n_housing_probe, 3)`` housing measurement-point displacements [m] (coupled)."""
        if not self.layout.n_housing:
            return jnp.zeros((0, 3))
        return (self.housing_probe_map @ self.layout.split(x)["z_housing"]).reshape(-1, 3)

    def initial_state(self):
        """Everything centred and at rest."""
        return jnp.zeros(self.layout.size)


def _add_rows(x, index, values):
    """``x`` with ``values`` added to its rows ``index`` (static, sorted): one fused
    concatenation of row slices, where ``x.at[index].add`` would be a scatter."""
    pieces, start, taken = [], 0, 0
    for a, b in runs(index):
        pieces += [x[start:a], x[a:b] + values[taken:taken + b - a]]
        start, taken = b, taken + b - a
    pieces.append(x[start:])
    return jnp.concatenate(pieces)


def _spread_columns(values, columns, n):
    """The ``(m, n)`` matrix with ``values`` in its static sorted ``columns`` and zeros
    elsewhere, as one concatenation of column pieces (no scatter)."""
    if len(columns) == n:
        return values
    pieces, start, taken = [], 0, 0
    for a, b in runs(columns):
        if a > start:
            pieces.append(jnp.zeros((values.shape[0], a - start), values.dtype))
        pieces.append(values[:, taken:taken + b - a])
        start, taken = b, taken + b - a
    if n > start:
        pieces.append(jnp.zeros((values.shape[0], n - start), values.dtype))
    return jnp.concatenate(pieces, axis=1)


def with_product_patterns(system):
    """``system`` (one, or a batch with the member axis first) with the zero patterns of
    its folded matrices (:class:`ProductPatterns`; for a batch their union over the
    members), so that a solve multiplies by their blocks only. Where the matrices are
    not concrete (a build under ``jit``, ``vmap`` or ``grad``) ``system`` is returned as
    it is: dense products."""
    if not _concrete(system):
        return system
    return dataclasses.replace(system, product_patterns=_patterns_of(system))


def _concrete(system):
    """Whether the folded matrices of ``system`` are concrete (not traced)."""
    leaves = (system.linear_matrices, system.kernel_input_map, system.kernel_output_map)
    return not any(isinstance(leaf, jax.core.Tracer) for leaf in leaves)


def _patterns_of(system):
    """The :class:`ProductPatterns` of the (concrete, possibly batched) folded matrices."""
    stacked, Q, input_columns, output_columns = _nonzeros(system)
    return ProductPatterns(RowBlocks.of(stacked), RowBlocks.of(Q), input_columns,
                           output_columns)


def _nonzeros(system):
    """``(stacked, Q, input columns, output columns)``: where the stacked products matrix
    and ``Q`` are nonzero (united over a batch's members), the state columns ``P`` uses
    and the film outputs the force rows of ``Q`` use."""
    speed, force = system._speed_rows(), system._force_rows()
    n = system.layout.size
    A = (np.asarray(system.linear_matrices) != 0).reshape(-1, 3, n, n).any(axis=0)
    P = nonzero_pattern(system.kernel_input_map)
    Q = nonzero_pattern(system.kernel_output_map)
    stacked = np.concatenate([A[0][force], A[1][speed], A[2][speed], P])
    return (stacked, Q, tuple(int(c) for c in np.flatnonzero(P.any(axis=0))),
            tuple(int(c) for c in np.flatnonzero(Q[force].any(axis=0))))


def check_product_patterns(system):
    """Raise ``ValueError`` where ``system``'s matrices (concrete) have a nonzero entry
    outside the zero patterns it carries (matrices changed after the build); nothing to
    check without patterns or under a transform."""
    patterns = system.product_patterns
    if patterns is None or not _concrete(system):
        return
    stacked, Q, input_columns, output_columns = _nonzeros(system)
    if not (patterns.stacked.covers(stacked) and patterns.outputs.covers(Q)
            and set(input_columns) <= set(patterns.input_columns)
            and set(output_columns) <= set(patterns.output_columns)):
        raise ValueError(
            "RunUpSystem: its matrices have nonzero entries outside the zero patterns found "
            "when it was built (changed afterwards?); build it again, or apply "
            "rotorjax.dynamics.system.with_product_patterns to the changed system")


def _coordinate_scale(T, dof_names, length_scale):
    """Per reduced coordinate: length_scale / largest translation it causes."""
    translational = np.array([n.startswith(("x", "y")) for n in dof_names])
    peak = jnp.max(jnp.abs(T[translational]), axis=0)
    return length_scale / jnp.where(peak > 0, peak, 1.0)


def _second_order_dynamics(M, stiffness_like, damping_like, inputs, scale):
    """Scaled first-order form of M q'' = sum(-K_i q) + sum(-C_j q') + B u.

    With q = D z and q' = w0 D v: dv/dt = [-(D^-1 M^-1 K_i D)/w0 ..., -D^-1 M^-1 C_j D ...,
    D^-1 M^-1 B / w0] @ [z..., v..., u].
    """
    w0 = OMEGA_REF
    mass = lx.MatrixLinearOperator(M, lx.positive_semidefinite_tag)

    def mass_solve(rhs):
        """M^-1 rhs (columns or a vector) by Cholesky (lineax), no explicit inverse."""
        def solve(b):
            return lx.linear_solve(mass, b, lx.Cholesky()).value
        return solve(rhs) if rhs.ndim == 1 else jax.vmap(solve, in_axes=1, out_axes=1)(rhs)

    D, D_inv = scale[:, None], 1.0 / scale[:, None]
    blocks = [-(D_inv * mass_solve(K)) * D.T / w0 for K in stiffness_like]
    blocks += [-(D_inv * mass_solve(C)) * D.T for C in damping_like]
    blocks += [D_inv * mass_solve(inputs) / w0]
    return jnp.concatenate(blocks, axis=1), mass_solve


def build_system(model, coupling: Coupling | str = Coupling.RIGID) -> RunUpSystem:
    """Reduce the rotor (and take the reduced housing) of ``model``; precompute the ODE.

    ``coupling`` (a :class:`rotorjax.Coupling` or its name): ``"rigid"`` (rigid bearing
    shells; ``"decoupled"`` builds the same ODE) or ``"coupled"`` (the housing modes are
    states and the outer films act between ring and shell).

    Compiled as one program per model structure (float leaves traced, Python floats
    included): called eagerly, the reduction and the folding were some eighty small
    programs compiled one by one (passenger-car preset, one core: 9.2-9.4 s against
    5.2 s for the one program; docs/numerics.md, "How XLA runs on the CPU").
    """
    coupling = Coupling.parse(coupling).dynamics
    if coupling is Coupling.COUPLED and model.housing is None:
        raise ValueError("coupling='coupled' needs a model with a housing")
    floats_traced = jax.tree_util.tree_map(
        lambda leaf: jnp.asarray(leaf, dtype=float) if isinstance(leaf, float) else leaf, model)
    return with_product_patterns(_build_system(floats_traced, coupling))


@eqx.filter_jit
def _build_system(model, coupling: Coupling) -> RunUpSystem:
    """:func:`build_system`, compiled (``coupling`` static, already parsed and checked)."""
    rotor = model.rotor
    names = tuple(rotor.dof_names)
    interface = [names.index(f"{a}{b.node}") for b in model.bearings for a in ("x", "y")]
    reduced = craig_bampton(rotor, interface, model.n_modes)
    T = reduced.T
    clearances = [[b.inner.clearance, b.outer.clearance] for b in model.bearings]
    length_scale = jnp.min(jnp.array(clearances))
    scale = _coordinate_scale(T, names, length_scale)

    journal_rows = jnp.concatenate([_rows(names, T, b.node) for b in model.bearings])
    unbalance_basis = jnp.stack([rotor.unbalance_force(0.0, 1.0, 0.0),
                                 rotor.unbalance_force(0.5 * np.pi, 1.0, 0.0)], axis=1)
    inputs = jnp.concatenate([journal_rows.T, T.T @ unbalance_basis], axis=1)
    rotor_dynamics, mass_solve = _second_order_dynamics(
        reduced.M, [reduced.K, reduced.K_acc], [reduced.C, reduced.G], inputs, scale)
    gravity_field = jnp.array([-model.gravity if n.startswith("y") else 0.0 for n in names])
    gravity_force = T.T @ (rotor.M @ gravity_field)
    rotor_constant = mass_solve(gravity_force) / (scale * OMEGA_REF)

    housing_dynamics = shell_map = housing_probe_map = None
    n_h, modal = 0, False
    if coupling is Coupling.COUPLED:
        M_h, K_h, C_h, shell_rows, probe_rows, modal = _housing_coordinates(model.housing)
        n_h = M_h.shape[0]
        h_scale = _coordinate_scale(shell_rows, ["x"] * shell_rows.shape[0], length_scale)
        housing_dynamics, _ = _second_order_dynamics(M_h, [K_h], [C_h], shell_rows.T, h_scale)
        shell_map = shell_rows * h_scale[None, :]
        housing_probe_map = probe_rows * h_scale[None, :]

    system = RunUpSystem(
        layout=StateLayout(n_rotor=T.shape[1], n_bearings=len(model.bearings), n_housing=n_h),
        rotor_dynamics=rotor_dynamics,
        rotor_constant=rotor_constant,
        journal_map=journal_rows * scale[None, :],
        rotor_basis=T * scale[None, :],
        probe_map=jnp.concatenate([_rows(names, T, n) for n in model.probe_nodes]) * scale[None, :],
        bearings=tuple(model.bearings),
        length_scale=length_scale,
        gravity=jnp.asarray(model.gravity, dtype=float),
        housing_dynamics=housing_dynamics,
        shell_map=shell_map,
        housing_probe_map=housing_probe_map,
        housing_modal=modal,
    )
    return system.folded()


def _housing_coordinates(housing):
    """``(M, K, C, shell rows, probe rows, modal)`` of the coupled housing: in its modal
    coordinates where it has them (a :class:`rotorjax.reduction.housing.ReducedHousing`:
    ``modes()``, mass-normalised, its damping modal by construction), so that ``M = I``
    and ``K``, ``C`` are diagonal (``modal`` True: the linear solves then invert the
    housing's block as a diagonal plus the shell forces' rank-4 term,
    :class:`rotorjax.dynamics.rosenbrock.DiagonalSubsystem`); else in its own
    coordinates (any linear structure with ``M, K, C, shell_map, probe_map``). The same
    equations either way: ``q = Phi eta`` with ``Phi^T M Phi = I``, ``Phi^T K Phi =
    diag(omega^2)``, ``Phi^T C Phi = diag(2 zeta omega)`` (Chopra, *Dynamics of
    Structures*, 4th ed., 2012, Sec. 10.10 and 11.5)."""
    if callable(getattr(housing, "modes", None)):
        modes = housing.modes()
        n = modes.omega.shape[0]
        return (jnp.eye(n, dtype=modes.omega.dtype), jnp.diag(modes.omega ** 2),
                jnp.diag(2.0 * modes.damping_ratio * modes.omega),
                modes.shell_gain.reshape(-1, n), modes.probe_gain.reshape(-1, n), True)
    n = housing.M.shape[0]
    return (housing.M, housing.K, housing.C, housing.shell_map.reshape(-1, n),
            housing.probe_map.reshape(-1, n), False)
