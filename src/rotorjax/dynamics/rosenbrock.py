"""Stiffly accurate, L-stable Rosenbrock methods (RODAS4, Rodas5P) as diffrax solvers.

A Rosenbrock method replaces the Newton iterations of an implicit Runge-Kutta step by
linear solves with one matrix per step. Each step costs one dense Jacobian of the
vector field (forward mode; the time derivative is one more column of the same pass),
one factorisation of ``W = I / gamma - h J`` and, per stage, one evaluation of the
vector field and one linear solve; there is no nonlinear iteration. Up to
:data:`EXPLICIT_INVERSE_MAX_SIZE` unknowns the inverse is formed explicitly (Gauss-Jordan
with partial pivoting) and each solve is one matrix-vector product, because a compiled
step of a few dozen states costs per operation, not per flop: a product is one
operation where a pair of triangular solves is several; larger systems keep an LU
(:func:`_w_solver`).

Formulation (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
1996, Sec. IV.7, the implementation without matrix-vector products; multiplied by h):

    (I / gamma - h J) u_i = h f(t0 + alpha_i h, y0 + sum_j a_ij u_j)
                            + sum_j c_ij u_j + gamma_i h^2 df/dt,
    y1 = y0 + sum_i m_i u_i,     error estimate  sum_i e_i u_i,

with ``J = df/dy`` and ``df/dt`` at (t0, y0). The transformed coefficients relate to
those of the method ``(alpha_ij, gamma_ij, b_i)`` by ``a = alpha Gamma^-1``,
``c = diag(1/gamma) - Gamma^-1``, ``m = b Gamma^-1``, with ``alpha_i = sum_j alpha_ij``
and ``gamma_i = sum_j gamma_ij`` (tests/test_rosenbrock.py recovers the method and
checks its order conditions, those of the embedded method and of the dense output).

Both methods are A-stable and stiffly accurate (``m`` is the last row of ``a`` plus the
last stage, so R(inf) = 0), hence L-stable, and so is the embedded solution, which omits
the last stage: the error estimate is the last increment.
Dense output, with rows ``r_k = sum_i h_ki u_i``:

    y(t0 + theta h) = (1 - theta) y0 + theta (y1 + (1 - theta) (r_1 + theta (r_2 + ...))).

Coefficients:

- RODAS4: Hairer & Wanner, Sec. VI.4 and their code rodas.f (coefficient set 1,
  gamma = 0.25, order 4(3)), as reproduced digit for digit in OrdinaryDiffEq.jl
  (``Rodas4Tableau``), KPP (``Rodas4``) and OpenFOAM (``rodas34``); the order-3 dense
  output of rodas.f (function CONTRO) as in OrdinaryDiffEq.jl (``h21 .. h35``).
- Rodas5P: G. Steinebach, "Construction of Rosenbrock-Wanner method Rodas5P and
  numerical benchmarks within the Julia Differential Equations package", BIT Numer.
  Math. 63, 27 (2023); coefficients and the order-4 dense output as in OrdinaryDiffEq.jl
  (``Rodas5PTableau``). Order 5(4), 8 stages, gamma = 0.2119...; built to keep its
  order on Prothero-Robinson-type problems (stiff modes driven by a time-dependent
  forcing), where RODAS4's order drops.
"""

import dataclasses
from collections.abc import Callable
from typing import ClassVar

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import jax.tree_util as jtu
import numpy as np
from diffrax._term import WrapTerm  # the direction wrapper diffeqsolve puts around terms
from jax.flatten_util import ravel_pytree

from rotorjax.dynamics.row_blocks import take_runs


@dataclasses.dataclass(frozen=True)
class RosenbrockTableau:
    """Coefficients of a Rosenbrock method in the transformed formulation (module doc).

    ``a`` and ``c`` are strictly lower triangular (stages x stages); ``nodes`` are the
    alpha_i, ``time_weights`` the gamma_i of the df/dt term, ``solution_weights`` m,
    ``error_weights`` e, ``dense_weights`` the rows h_k of the dense output; ``order``
    is that of the solution (the embedded one has ``order - 1``).
    """

    order: int
    gamma: float
    a: np.ndarray
    c: np.ndarray
    nodes: np.ndarray
    time_weights: np.ndarray
    solution_weights: np.ndarray
    error_weights: np.ndarray
    dense_weights: np.ndarray

    def __post_init__(self):
        stages = len(self.nodes)
        for name in ("a", "c"):
            matrix = getattr(self, name)
            if matrix.shape != (stages, stages) or np.any(np.triu(matrix) != 0):
                raise ValueError(f"RosenbrockTableau.{name} must be strictly lower triangular")
        for name in ("time_weights", "solution_weights", "error_weights"):
            if getattr(self, name).shape != (stages,):
                raise ValueError(f"RosenbrockTableau.{name} must have one entry per stage")
        if self.dense_weights.ndim != 2 or self.dense_weights.shape[1] != stages:
            raise ValueError("RosenbrockTableau.dense_weights must have shape (rows, stages)")
        if self.nodes[0] != 0:
            raise ValueError("RosenbrockTableau.nodes must start at 0 (first stage at t0)")
        if not self.gamma > 0:
            raise ValueError("RosenbrockTableau.gamma must be positive")

    @property
    def stages(self):
        return len(self.nodes)


def _stiffly_accurate(order, gamma, a, c, nodes, time_weights, dense_weights, final_stages):
    """Tableau whose last ``final_stages`` stages sit at t0 + h and each add the previous
    increment (``a`` lists the rows up to the first of them), solution = last stage."""
    stages = len(c) + 1
    last_row = list(a[-1])
    rows = list(a[:-1]) + [last_row + [1.0] * k for k in range(final_stages)]
    a_matrix = np.zeros((stages, stages))
    c_matrix = np.zeros((stages, stages))
    for i in range(1, stages):
        a_matrix[i, :i] = rows[i - 1]
        c_matrix[i, :i] = c[i - 1]
    padding = stages - len(nodes)
    return RosenbrockTableau(
        order=order,
        gamma=gamma,
        a=a_matrix,
        c=c_matrix,
        nodes=np.array(list(nodes) + [1.0] * padding),
        time_weights=np.array(list(time_weights) + [0.0] * padding),
        solution_weights=np.array(last_row + [1.0] * final_stages),
        error_weights=np.eye(stages)[-1],
        dense_weights=np.array([list(row) + [0.0] * (stages - len(row)) for row in dense_weights]),
    )


RODAS4_TABLEAU = _stiffly_accurate(
    order=4,
    gamma=0.25,
    a=[
        [1.544000000000000],
        [0.9466785280815826, 0.2557011698983284],
        [3.314825187068521, 2.896124015972201, 0.9986419139977817],
        [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950],
    ],
    c=[
        [-5.668800000000000],
        [-2.430093356833875, -0.2063599157091915],
        [-0.1073529058151375, -9.594562251023355, -20.47028614809616],
        [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160],
        [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
         -6.058818238834054],
    ],
    nodes=[0.0, 0.386, 0.21, 0.63],
    time_weights=[0.25, -0.1043, 0.1035, -0.03620000000000023],
    dense_weights=[
        [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823,
         1.025137723295662],
        [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386,
         -6.594389125716872],
    ],
    final_stages=2,
)

RODAS5P_TABLEAU = _stiffly_accurate(
    order=5,
    gamma=0.21193756319429014,
    a=[
        [3.0],
        [2.849394379747939, 0.45842242204463923],
        [-6.954028509809101, 2.489845061869568, -10.358996098473584],
        [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641],
        [-7.502846399306121, 2.561846144803919, -11.627539656261098, -0.18268767659942256,
         0.030198172008377946],
    ],
    c=[
        [-14.155112264123755],
        [-17.97296035885952, -2.859693295451294],
        [147.12150275711716, -1.41221402718213, 71.68940251302358],
        [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306],
        [24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125,
         -0.6610691825249471],
        [30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783,
         -19.097331116725623, -28.087943162872662],
        [37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047,
         -40.06618937091002, -54.66780262877968, -9.48861652309627],
    ],
    nodes=[0.0, 0.6358126895828704, 0.4095798393397535, 0.9769306725060716,
           0.4288403609558664],
    time_weights=[0.21193756319429014, -0.42387512638858027, -0.3384627126235924,
                  1.8046452872882734, 2.325825639765069],
    dense_weights=[
        [25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204,
         0.524948541321073, 1.1241088310450404, 0.4272876194431874, -0.17202221070155493],
        [-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796,
         20.176138334709044, 15.98066361424651, -6.789040303419874, -6.710236069923372],
        [11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643,
         -52.072871366152654, -59.78993625266729, -0.15582684282751913, 4.883087185713722],
    ],
    final_stages=3,
)


def _rescale(t0, t, t1):
    """(t - t0) / (t1 - t0), and 0 on a zero-length interval (as diffrax does)."""
    empty = t0 == t1
    return jnp.where(empty, 0.0, t - t0) / jnp.where(empty, 1.0, t1 - t0)


class RosenbrockInterpolation(dfx.AbstractLocalInterpolation):
    """Dense output of one Rosenbrock step over [t0, t1] (module doc); ``rows`` holds
    the r_k, stacked along a leading axis of each leaf."""

    t0: float
    t1: float
    y0: object
    y1: object
    rows: object

    def evaluate(self, t0, t1=None, left=True):
        del left
        if t1 is not None:
            return jtu.tree_map(jnp.subtract, self.evaluate(t1), self.evaluate(t0))
        theta = _rescale(self.t0, t0, self.t1)

        def _point(y0, y1, rows):
            correction = rows[-1]
            for row in rows[-2::-1]:
                correction = row + theta * correction
            return (1 - theta) * y0 + theta * (y1 + (1 - theta) * correction)

        return jtu.tree_map(_point, self.y0, self.y1, self.rows)


class DiagonalSubsystem(eqx.Module):
    """A linear subsystem in its modal coordinates, driven by the rest through a few inputs.

    For the velocity rows ``s`` of a :class:`LinearisedODETerm`'s ``subsystem``, with
    ``z_s`` their kinematic partners (positions whose rate they are), the Jacobian has the
    form

        J[s, s] = diag(velocity_diagonal) + input_map X,
        J[s, z_s] = diag(position_diagonal) + input_map Y,

    for any ``X``, ``Y`` (the inputs' own slopes, whatever the state): uncoupled damped
    oscillators (modal damping and stiffness on the diagonals) whose only coupling is
    through the ``r`` columns of ``input_map``, e.g. a housing in its modal coordinates
    driven by the bearing-shell forces (``r = 4`` for two shells). The solver then inverts
    that block of the Schur complement as a diagonal plus a rank-``r`` term
    (:func:`_diagonal_plus_low_rank_inverse`): one ``r x r`` elimination instead of one
    pivot column per mode. It must hold exactly (the order conditions assume the exact
    ``W^-1``); tests/test_rosenbrock.py checks the inverse, and tests/test_coupled.py the
    run-up's housing.
    """

    input_map: jax.Array
    """``(n_s, r)``: the columns through which the rest of the state enters the rows s."""
    input_pinv: jax.Array
    """``(r, n_s)``: a left inverse of ``input_map`` (:meth:`of` takes the pseudo-inverse)."""
    velocity_diagonal: jax.Array
    position_diagonal: jax.Array

    @classmethod
    def of(cls, input_map, velocity_diagonal, position_diagonal):
        return cls(input_map, jnp.linalg.pinv(input_map), velocity_diagonal,
                   position_diagonal)


class LinearisedODETerm(dfx.ODETerm):
    """An ODETerm that also knows its own linearisation.

    ``linearise(t, y, args) -> (f, df/dy, df/dt)`` for a flat array state ``y``. A
    Rosenbrock solver uses it instead of ``jax.jacfwd`` of the whole vector field: a
    problem whose nonlinearity sits in a few inputs (the films of a rotor) supplies a
    Jacobian far cheaper than ``n`` tangents through the right-hand side. It must be the
    exact Jacobian (the order conditions assume it).
    """

    linearise: Callable
    kinematics: tuple | None = eqx.field(static=True, default=None)
    """Optional ``(z_index, v_index, rate)``: the rows ``z_index`` of the field are exactly
    ``rate * y[v_index]`` (positions whose derivative is a scaled velocity). The solver
    then eliminates them from every linear solve (:func:`_kinematic_solver`)."""
    subsystem: tuple | None = eqx.field(static=True, default=None)
    """Optional state indices of a block of the other (not kinematic) rows, e.g. the
    velocities of a linear subsystem such as a flexible housing. Where the rows left after
    the kinematic elimination are too many for one explicit inverse, the solver inverts
    this block and its Schur complement separately (:func:`_block_inverse`): two small
    inverses instead of one large one or an LU."""
    subsystem_structure: DiagonalSubsystem | None = None
    """Optional: the ``subsystem`` is modal with a few inputs (:class:`DiagonalSubsystem`),
    and its block of every linear solve is inverted as a diagonal plus a low-rank term
    (needs ``kinematics`` and ``subsystem``)."""


def _unwrap(terms):
    """The term inside diffeqsolve's direction wrappers, and the integration direction."""
    direction = 1
    while isinstance(terms, WrapTerm):
        direction = direction * terms.direction
        terms = terms.term
    return terms, direction


def _own_subsystem(terms):
    """The ``subsystem`` indices of a (possibly wrapped) LinearisedODETerm, else None."""
    term, _ = _unwrap(terms)
    if not isinstance(term, LinearisedODETerm) or term.subsystem is None:
        return None
    return np.asarray(term.subsystem)


def _own_structure(terms):
    """The ``subsystem_structure`` of a (possibly wrapped) LinearisedODETerm, else None."""
    term, _ = _unwrap(terms)
    if not isinstance(term, LinearisedODETerm):
        return None
    return term.subsystem_structure


def _own_kinematics(terms):
    """``(z_index, v_index, rate)`` of a (possibly wrapped) LinearisedODETerm, else None;
    ``rate`` carries the integration direction (dy/ds = d f)."""
    term, direction = _unwrap(terms)
    if not isinstance(term, LinearisedODETerm) or term.kinematics is None:
        return None
    z_index, v_index, rate = term.kinematics
    return np.asarray(z_index), np.asarray(v_index), direction * rate


EXPLICIT_INVERSE_MAX_SIZE = 24
"""Largest system (after the kinematic elimination) whose inverse the solver forms
explicitly in one Gauss-Jordan elimination (of the Schur complement, where there are
kinematic rows: :func:`_kinematic_explicit_factors`); larger ones are inverted by blocks where the
term names a ``subsystem`` (:data:`BLOCK_INVERSE_MAX_SIZE`), else keep an LU
factorisation and two triangular solves per stage (measured: the one explicit inverse
wins for the 18 x 18 rigid run-up and loses for the 46 x 46 coupled one,
docs/numerics.md "Linear solves")."""

BLOCK_INVERSE_MAX_SIZE = 32
"""Largest block of a block inverse (:func:`_block_inverse`): the ``subsystem`` and the
rest of the rows left after the kinematic elimination must each fit (the coupled run-up:
28 housing and 18 rotor and ring rows)."""


def _schur_complement(h_jac, h, gamma, z_index, v_index, rate):
    """The Schur complement of the kinematic rows z of ``W = I / gamma - h J`` (rows z of
    the field are ``rate * y_v``), with what the back-substitution needs.

    With ``o`` the other rows (they contain v) and E selecting v from them, the z rows
    of ``W u = r`` read ``u_z / gamma - h rate E u_o = r_z``; substituting
    ``u_z = gamma (r_z + h rate E u_o)`` into the o rows leaves

        S u_o = r_o + gamma (h J_oz) r_z,   S = I / gamma - h J_oo - gamma h rate (h J_oz) E,

    one system of the size of ``o`` (18 instead of 34 for the rigid run-up).
    """
    n = h_jac.shape[0]
    other = np.setdiff1d(np.arange(n), z_index)
    v_in_other = np.searchsorted(other, v_index)
    if not np.array_equal(other[v_in_other], v_index):
        raise ValueError("LinearisedODETerm.kinematics: v_index must not overlap z_index")
    hj_o = take_runs(h_jac, other, axis=0)
    hj_oo, hj_oz = take_runs(hj_o, other, axis=1), take_runs(hj_o, z_index, axis=1)
    coupling = gamma * h * rate
    # E puts column j of hJ_oz at column v_j.
    schur = _add_columns(jnp.eye(other.size, dtype=h_jac.dtype) / gamma - hj_oo, v_in_other,
                         -coupling * hj_oz)
    return schur, hj_oz, other, v_in_other, coupling


def _add_columns(x, index, values):
    """``x.at[:, index].add(values)`` for static ``index``: where ``index`` is sorted, one
    fused concatenation of column slices instead of a scatter (the kinematic pairs of a
    state layout are); otherwise the scatter."""
    index = np.asarray(index)
    if np.any(np.diff(index) <= 0):
        return x.at[:, index].add(values)
    breaks = np.flatnonzero(np.diff(index) != 1) + 1
    pieces, start, taken = [], 0, 0
    for run in np.split(index, breaks):
        a, b = int(run[0]), int(run[-1]) + 1
        pieces += [x[:, start:a], x[:, a:b] + values[:, taken:taken + b - a]]
        start, taken = b, taken + b - a
    pieces.append(x[:, start:])
    return jnp.concatenate(pieces, axis=1)


def _kinematic_explicit_factors(h_jac, h, gamma, z_index, v_index, rate):
    """``(factors, apply)`` as :func:`_kinematic_block_factors`, with the Schur complement
    S inverted whole by Gauss-Jordan elimination (the small systems: the rigid run-up's
    18 rows). Each solve is one product with the rows o of ``W^-1``, ``G = [S^-1, C]``
    (18 x 34 for the rigid run-up), and one fused expression for the rows z: half the
    product with the whole ``W^-1`` that an earlier release formed, and none of its
    assembly (a rigid step 17.2 -> 16.3 us, with XLA compiling the step loop as one
    kernel; docs/numerics.md, "Linear solves")."""
    return _kinematic_rows_factors(h_jac, h, gamma, z_index, v_index, rate,
                                   _gauss_jordan_inverse)


def _kinematic_block_factors(h_jac, h, gamma, z_index, v_index, rate, subsystem,
                             structure=None):
    """``(factors, apply)`` with ``apply(factors, rhs) = (I / gamma - h J)^-1 rhs``, from
    the explicit inverse of the Schur complement S of the kinematic rows
    (:func:`_schur_complement`), formed by blocks with the state indices ``subsystem`` as
    the block eliminated first (:func:`_block_inverse`).

    The rows o of ``W^-1`` are ``G = [S^-1, C]`` with ``C = gamma S^-1 (h J_oz)`` (from
    ``u_o = S^-1 (r_o + gamma (h J_oz) r_z)``), kept with
    their columns in the state's order, so a solve is one product ``u_o = G rhs`` and one
    fused expression ``u_z = gamma r_z + gamma h rate E u_o`` that also puts every row in
    its place (the rows z of ``W^-1`` are never formed).

    With a ``structure`` (:class:`DiagonalSubsystem`) the subsystem's block of S is a
    diagonal plus a low-rank term and is inverted as that
    (:func:`_diagonal_plus_low_rank_inverse`): its diagonal is
    ``1 / gamma - h d_v - gamma h rate h d_z`` (``d_v``, ``d_z`` the structure's velocity
    and position diagonals, the second through the kinematic columns of S)."""
    other = np.setdiff1d(np.arange(h_jac.shape[0]), z_index)
    first = _positions(other, subsystem)
    invert_first = None  # Gauss-Jordan (_block_inverse's default)
    if structure is not None:
        diagonal = (1.0 / gamma - h * structure.velocity_diagonal
                    - gamma * h * rate * h * structure.position_diagonal)

        def invert_first(block):
            return _diagonal_plus_low_rank_inverse(block, diagonal, structure.input_map,
                                                   structure.input_pinv)
    return _kinematic_rows_factors(
        h_jac, h, gamma, z_index, v_index, rate,
        lambda schur: _block_inverse(schur, first, invert_first))


def _kinematic_rows_factors(h_jac, h, gamma, z_index, v_index, rate, invert):
    """``(factors, apply)`` of :func:`_kinematic_block_factors` and
    :func:`_kinematic_explicit_factors`, with ``invert(S)`` the explicit inverse of the
    Schur complement (:func:`_schur_complement`)."""
    schur, hj_oz, other, v_in_other, coupling = _schur_complement(
        h_jac, h, gamma, z_index, v_index, rate)
    schur_inverse = invert(schur)
    ordered = jnp.concatenate([schur_inverse, gamma * (schur_inverse @ hj_oz)], axis=1)
    back = np.argsort(np.concatenate([other, z_index]))

    def apply(factors, rhs):
        rows_o, coupling = factors
        u_o = rows_o @ rhs
        u_z = (gamma * take_runs(rhs, z_index, axis=0)
               + coupling * take_runs(u_o, v_in_other, axis=0))
        return take_runs(jnp.concatenate([u_o, u_z]), back, axis=0)

    return (take_runs(ordered, back, axis=1), coupling), apply


def _kinematic_lu_factors(h_jac, h, gamma, z_index, v_index, rate):
    """``(factors, apply)`` as :func:`_kinematic_block_factors`, by an LU of the Schur
    complement S (:func:`_schur_complement`) and a pair of triangular solves per
    right-hand side."""
    schur, hj_oz, other, v_in_other, coupling = _schur_complement(
        h_jac, h, gamma, z_index, v_index, rate)
    back = np.argsort(np.concatenate([other, z_index]))

    def apply(factors, rhs):
        lu_and_pivots, hj_oz, coupling = factors
        r_z, r_o = take_runs(rhs, z_index, axis=0), take_runs(rhs, other, axis=0)
        u_o = jsl.lu_solve(lu_and_pivots, r_o + gamma * (hj_oz @ r_z))
        u_z = gamma * r_z + coupling * take_runs(u_o, v_in_other, axis=0)
        return take_runs(jnp.concatenate([u_o, u_z]), back, axis=0)

    return (jsl.lu_factor(schur), hj_oz, coupling), apply


def _w_factors(h_jac, h, gamma, kinematics, subsystem, structure=None):
    """``(factors, apply)``: what a solve with ``W = I / gamma - h J`` needs, computed once
    per step, and the solve ``apply(factors, rhs)`` (:func:`_w_solver`)."""
    n = h_jac.shape[0]
    if kinematics is not None:
        z_index = np.asarray(kinematics[0])
        size = n - z_index.size
        if structure is not None and _fits_blocks(size, subsystem, structured=True):
            return _kinematic_block_factors(h_jac, h, gamma, *kinematics, subsystem,
                                            structure)
        if size <= EXPLICIT_INVERSE_MAX_SIZE:
            return _kinematic_explicit_factors(h_jac, h, gamma, *kinematics)
        if _fits_blocks(size, subsystem):
            return _kinematic_block_factors(h_jac, h, gamma, *kinematics, subsystem)
        return _kinematic_lu_factors(h_jac, h, gamma, *kinematics)
    w = jnp.eye(n, dtype=h_jac.dtype) / gamma - h_jac
    if n <= EXPLICIT_INVERSE_MAX_SIZE:
        return _gauss_jordan_inverse(w), jnp.matmul
    if _fits_blocks(n, subsystem):
        return _block_inverse(w, _positions(np.arange(n), subsystem)), jnp.matmul
    return jsl.lu_factor(w), jsl.lu_solve


def _w_solver(h_jac, h, gamma, kinematics, subsystem=None, structure=None):
    """``rhs -> (I / gamma - h J)^-1 rhs`` for every stage of one step.

    Up to :data:`EXPLICIT_INVERSE_MAX_SIZE` (after the kinematic elimination) the
    inverse is formed once and each solve is one matrix-vector product: a compiled step
    of this size costs per operation, and a product is one where a pair of triangular
    solves is several. Larger systems with a ``subsystem`` (state indices, see
    :class:`LinearisedODETerm`) whose two blocks fit :data:`BLOCK_INVERSE_MAX_SIZE` form
    the inverse by blocks (:func:`_block_inverse`); the others keep the LU factorisation.
    A modal subsystem (``structure``, :class:`DiagonalSubsystem`, with ``kinematics``)
    takes the block inverse whatever the size, its own block by
    :func:`_diagonal_plus_low_rank_inverse`, where the other rows fit.

    Each solve is differentiated as the solve it is (:func:`_solve_of_w`): one more solve
    per tangent, never the derivative of the inverse or of the factorisation.
    """
    factors, apply = _w_factors(h_jac, h, gamma, kinematics, subsystem, structure)
    if kinematics is None:
        z_index = v_index = np.zeros(0, dtype=int)
        rate = jnp.zeros((), h_jac.dtype)
    else:
        z_index, v_index, rate = kinematics
        z_index, v_index = np.asarray(z_index), np.asarray(v_index)
    solve = _solve_of_w(apply, z_index, v_index)
    return lambda rhs: solve(factors, h_jac, h, rate, rhs)


def _solve_of_w(apply, z_index, v_index):
    """``(factors, h_jac, h, rate, rhs) -> u = W^-1 rhs`` (``factors`` those of
    :func:`_w_factors` for this ``h_jac, h, rate``), with the derivative of a solve.

    ``W = I / gamma - M`` with ``M`` the rows o of ``h_jac`` and, in the kinematic rows z,
    ``h rate`` at the entries ``(z_j, v_j)``; from ``W u = rhs``,

        du = W^-1 (drhs + dM u),

    one more application of the same factors per tangent: a matrix-vector product where
    the derivative of an explicit inverse, ``W^-1 dM W^-1``, is two matrix products per
    step and tangent, and in reverse mode per stage one outer product of the size of the
    rows o (Hairer & Wanner, Sec. IV.7; the standard derivative of a linear solve, e.g.
    Giles, "An extended collection of matrix derivative results", 2008). The factors'
    own tangent is not used (it only enters derivatives of second order, through the
    factors' computation: ``apply`` is differentiated there as the operations it is)."""

    @jax.custom_jvp
    def solve(factors, h_jac, h, rate, rhs):
        return apply(factors, rhs)

    @solve.defjvp
    def _jvp(primals, tangents):
        factors, h_jac, h, rate, rhs = primals
        _, dh_jac, dh, drate, drhs = tangents
        u = apply(factors, rhs)
        dm_u = dh_jac @ u
        if z_index.size:  # the rows z of M are h rate E, whatever h_jac holds there
            along_v = np.arange(h_jac.shape[-1])
            along_v[z_index] = v_index
            kinematic = np.zeros(h_jac.shape[-1], dtype=bool)
            kinematic[z_index] = True
            dm_u = jnp.where(kinematic, (rate * dh + h * drate) * take_runs(u, along_v, axis=0),
                             dm_u)
        return u, apply(factors, drhs + dm_u)

    return solve


def _fits_blocks(size, subsystem, structured=False):
    """Whether a ``subsystem`` is given and it and the other ``size - len(subsystem)``
    rows each fit :data:`BLOCK_INVERSE_MAX_SIZE` (and neither is empty); a ``structured``
    subsystem (no elimination of its own) may be of any size."""
    if subsystem is None:
        return False
    block = np.asarray(subsystem).size
    largest = size - block if structured else max(block, size - block)
    return 0 < block < size and largest <= BLOCK_INVERSE_MAX_SIZE


def _positions(index, subset):
    """Positions of the state indices ``subset`` within the sorted state indices ``index``."""
    index, subset = np.asarray(index), np.unique(np.asarray(subset))
    positions = np.searchsorted(index, subset)
    if np.any(positions >= index.size) or not np.array_equal(
            index[np.minimum(positions, index.size - 1)], subset):
        raise ValueError("LinearisedODETerm.subsystem must be state indices of rows that "
                         "are not kinematic")
    return positions


def _block_inverse(matrix, first, invert_first=None):
    """The inverse of ``matrix`` by block elimination: the rows and columns ``first``
    (static positions) form the block ``A`` inverted first, the others ``D``::

        [A B; C D]^-1 = [A^-1 + A^-1 B T^-1 C A^-1, -A^-1 B T^-1; -T^-1 C A^-1, T^-1],
        T = D - C A^-1 B,

    with ``A^-1`` and ``T^-1`` by Gauss-Jordan (:func:`_gauss_jordan_inverse`; Golub &
    Van Loan, *Matrix Computations*, 4th ed., 2013, Sec. 3.2.10 and 3.4), or ``A^-1`` by
    ``invert_first(A)`` where given. Two eliminations
    of the blocks' sizes cost far less than one of the whole (the work per pivot column
    grows with the square of the size). Pivoting stays inside each block: ``A`` itself
    must be well conditioned, as a diagonal block of ``W = I / gamma - h J`` for a
    damped linear subsystem (the housing of the coupled run-up) is.
    """
    n = matrix.shape[-1]
    first = np.asarray(first)
    rest = np.setdiff1d(np.arange(n), first)
    rows_a, rows_d = take_runs(matrix, first, axis=0), take_runs(matrix, rest, axis=0)
    m_aa, m_ad = take_runs(rows_a, first, axis=1), take_runs(rows_a, rest, axis=1)
    m_da, m_dd = take_runs(rows_d, first, axis=1), take_runs(rows_d, rest, axis=1)
    a_inverse = (_gauss_jordan_inverse if invert_first is None else invert_first)(m_aa)
    a_inverse_b = a_inverse @ m_ad
    c_a_inverse = m_da @ a_inverse
    t_inverse = _gauss_jordan_inverse(m_dd - m_da @ a_inverse_b)
    x_ad = -(a_inverse_b @ t_inverse)
    x_da = -(t_inverse @ c_a_inverse)
    x_aa = a_inverse - x_ad @ c_a_inverse
    ordered = jnp.concatenate([jnp.concatenate([x_aa, x_ad], axis=1),
                               jnp.concatenate([x_da, t_inverse], axis=1)], axis=0)
    back = np.argsort(np.concatenate([first, rest]))
    return take_runs(take_runs(ordered, back, axis=0), back, axis=1)


def _diagonal_plus_low_rank_inverse(matrix, diagonal, columns, left_inverse):
    """The inverse of ``matrix = diag(diagonal) + U Z`` for the ``(n, r)`` columns
    ``U = columns`` (``left_inverse`` a left inverse of U) and some ``(r, n)`` Z, by the
    Sherman-Morrison-Woodbury formula (Golub & Van Loan, *Matrix Computations*, 4th ed.,
    2013, Sec. 2.1.4):

        Z = U^+ (matrix - diag(diagonal)),
        matrix^-1 = D^-1 - D^-1 U (I_r + Z D^-1 U)^-1 Z D^-1,

    one ``r x r`` Gauss-Jordan elimination (:func:`_gauss_jordan_inverse`) and a few
    products instead of ``n`` pivot columns. Exact where ``matrix`` has that form: the
    part of ``matrix - D`` outside the span of U is not seen. ``diagonal`` must have no
    zero (for a damped modal subsystem in ``W = I / gamma - h J`` it is at least
    ``1 / gamma``).
    """
    inverse_diagonal = 1.0 / diagonal
    low_rank = left_inverse @ (matrix - jnp.diag(diagonal))  # Z
    d_inv_u = inverse_diagonal[:, None] * columns
    z_d_inv = low_rank * inverse_diagonal[None, :]
    capacitance = jnp.eye(columns.shape[1], dtype=matrix.dtype) + low_rank @ d_inv_u
    return jnp.diag(inverse_diagonal) - d_inv_u @ (_gauss_jordan_inverse(capacitance)
                                                   @ z_d_inv)


@jax.custom_jvp
def _gauss_jordan_inverse(matrix):
    """The inverse of a small matrix by Gauss-Jordan elimination in place with partial
    pivoting, one fused rank-one update per column (a LAPACK inverse is several slow
    library calls at this size; Golub & Van Loan, *Matrix Computations*, 4th ed., 2013,
    Sec. 3.4; Press et al., *Numerical Recipes*, 3rd ed., 2007, Sec. 2.1).

    Rows are not exchanged: column k eliminates with the largest remaining entry of its
    column, in whichever row it sits, and that row is marked used. In place, column k
    then holds the inverse's column of that pivot row, so the result is the work matrix
    with its rows gathered in pivot order and its columns put back in the order of the
    pivot rows (:func:`_eliminate`). Pure data flow (no branch, no sort, no scatter), so
    it compiles into the solver's step as it is under ``jit``, ``vmap`` and ``grad``.

    Its derivative is the inverse's own, ``d(A^-1) = -A^-1 dA A^-1`` (two products,
    :func:`_inverse_jvp`), not the elimination's: forward mode then costs two products
    instead of a tangent through every update, and reverse mode transposes those two
    products instead of storing and transposing the ``n`` updates.
    """
    return _eliminate(matrix)


@_gauss_jordan_inverse.defjvp
def _inverse_jvp(primals, tangents):
    (matrix,), (direction,) = primals, tangents
    inverse = _gauss_jordan_inverse(matrix)
    return inverse, -(inverse @ direction @ inverse)


def _eliminate(matrix):
    """Gauss-Jordan in place with partial pivoting (:func:`_gauss_jordan_inverse`).

    Step k with pivot row p, ``c`` the column k and ``r`` row p divided by its pivot
    after column k was set to the unit vector e_p: ``work <- work - c' r^T``, with
    ``c' = c`` except ``c'_p = c_p - 1``, leaves row p equal to r (the pivot row
    normalised, the pivot's own entry ``1 / c_p``) and every other row i with column k
    equal to ``-c_i / c_p``: the usual in-place update (Press et al., Sec. 2.1) as one
    rank-one update. The same arithmetic as on ``[A | I]`` (the identity column of row p
    is still e_p when column k is eliminated), on half the columns. After the n steps,
    row p_k of the work matrix is row k of the inverse of the row-permuted matrix
    ``A[p]``, which is ``A^-1[:, p]``: so ``A^-1 = work[p][:, q]`` with q the inverse
    permutation of p (``q[p_k] = k``), found by comparisons (a sort would keep XLA from
    compiling the solver's loop as one kernel).
    """
    n = matrix.shape[-1]
    rows = jnp.arange(n)
    columns = np.arange(n)
    work = matrix
    unused = jnp.ones(n, dtype=bool)
    pivots = []
    for k in range(n):
        column = work[:, k]
        pivot_row = jnp.argmax(jnp.where(unused, jnp.abs(column), -1.0))
        is_pivot = rows == pivot_row
        work = jnp.where(columns == k, is_pivot[:, None].astype(work.dtype), work)
        row = jax.lax.dynamic_index_in_dim(work, pivot_row, axis=0, keepdims=False)
        row = row / column[pivot_row]
        work = work - jnp.outer(jnp.where(is_pivot, column - 1.0, column), row)
        unused = unused & ~is_pivot
        pivots.append(pivot_row)
    pivots = jnp.stack(pivots)
    inverse_order = jnp.sum(jnp.where(pivots[:, None] == rows[None, :], rows[:, None], 0),
                            axis=0)
    return jnp.take(work[pivots], inverse_order, axis=1)


def _combination(coefficients, vectors, start=None):
    """``start + sum_j coefficients[j] vectors[j]``, the tableau's zeros left out (one fused
    elementwise expression in the compiled step)."""
    total = start
    for coefficient, vector in zip(coefficients, vectors, strict=True):
        if coefficient == 0.0:
            continue
        term = vector if coefficient == 1.0 else float(coefficient) * vector
        total = term if total is None else total + term
    return total


def _own_linearisation(terms, t, y, args):
    """``(f, df/dy, df/dt)`` of a (possibly wrapped) LinearisedODETerm, else None.

    diffeqsolve wraps terms for the integration direction d (internal time s = d t):
    dy/ds = d f(d s), so the Jacobian is d J and the time derivative d^2 f_t = f_t.
    """
    term, direction = _unwrap(terms)
    if not isinstance(term, LinearisedODETerm):
        return None
    f, jac, dfdt = term.linearise(direction * t, y, args)
    return direction * f, direction * jac, dfdt


class AbstractRosenbrock(dfx.AbstractAdaptiveSolver):
    """A Rosenbrock method given by its ``tableau`` (a class attribute), for ODETerms.

    Use it like any diffrax ODE solver, e.g.
    ``diffrax.diffeqsolve(diffrax.ODETerm(f), Rodas5P(), t0, t1, dt0, y0, args=args,
    stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-9))``, with
    ``SaveAt(ts=...)`` (dense output), events, ``jit``, ``vmap`` and forward- or
    reverse-mode differentiation. The state may be any pytree of float arrays; it is
    flattened for the dense Jacobian, which suits systems of up to a few hundred states.
    The Jacobian must be exact (the order conditions assume it): it is taken by
    ``jax.jacfwd`` of the vector field. ``unroll_stages=True`` writes the stages out
    instead of scanning over them (longer compiles; docs/numerics.md, "Solvers").
    """

    term_structure: ClassVar = dfx.ODETerm
    interpolation_cls: ClassVar = RosenbrockInterpolation
    tableau: ClassVar[RosenbrockTableau]
    unroll_stages: bool = eqx.field(static=True, default=False)

    def order(self, terms):
        del terms
        return self.tableau.order

    def error_order(self, terms):
        # The embedded solution has order p - 1: the estimate is O(h^p).
        del terms
        return self.tableau.order

    def init(self, terms, t0, t1, y0, args):
        del terms, t0, t1, y0, args
        return None

    def func(self, terms, t0, y0, args):
        return terms.vf(t0, y0, args)

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        del solver_state, made_jump
        tableau = self.tableau
        control = terms.contr(t0, t1)
        dt = t1 - t0
        y0_flat, unravel = ravel_pytree(y0)

        def increment(t, y_flat):
            """h f(t, y), flattened."""
            return ravel_pytree(terms.vf_prod(t, unravel(y_flat), args, control))[0]

        def increment_in_state_and_time(z):
            # z = (y, s) at time t0 + s h: the last Jacobian column is h^2 df/dt.
            value = increment(t0 + z[-1] * dt, z[:-1])
            return value, value

        linearised = _own_linearisation(terms, t0, y0, args)
        if linearised is not None:
            f, jac, dfdt = linearised
            f0, h_jac, h2_dfdt = dt * f, dt * jac, (dt * dt) * dfdt
        else:
            z0 = jnp.concatenate([y0_flat, jnp.zeros((1,), y0_flat.dtype)])
            jacobian, f0 = jax.jacfwd(increment_in_state_and_time, has_aux=True)(z0)
            h_jac, h2_dfdt = jacobian[:, :-1], jacobian[:, -1]
        solve_w = _w_solver(h_jac, dt, tableau.gamma, _own_kinematics(terms),
                            _own_subsystem(terms), _own_structure(terms))
        first = solve_w(f0 + tableau.time_weights[0] * h2_dfdt)
        if self.unroll_stages:
            increments = self._unrolled_stages(increment, t0, dt, y0_flat, h2_dfdt, solve_w,
                                               first)
        else:
            increments = self._scanned_stages(increment, t0, dt, y0_flat, h2_dfdt, solve_w,
                                              first)
        y1 = unravel(_combination(tableau.solution_weights, increments, y0_flat))
        y_error = unravel(_combination(tableau.error_weights, increments))
        rows = jnp.stack([_combination(row, increments) for row in tableau.dense_weights])
        dense_info = dict(y0=y0, y1=y1, rows=jax.vmap(unravel)(rows))
        return y1, y_error, dense_info, None, dfx.RESULTS.successful

    def _unrolled_stages(self, increment, t0, dt, y0_flat, h2_dfdt, solve_w, first):
        """The stages u_2 .. u_s written out: each combination of earlier stages is one
        fused expression with the tableau's constants (module doc)."""
        tableau = self.tableau
        increments = [first]
        for i in range(1, tableau.stages):
            y_stage = _combination(tableau.a[i, :i], increments, y0_flat)
            rhs = _combination(tableau.c[i, :i], increments,
                               increment(t0 + float(tableau.nodes[i]) * dt, y_stage))
            if tableau.time_weights[i] != 0.0:
                rhs = rhs + float(tableau.time_weights[i]) * h2_dfdt
            increments.append(solve_w(rhs))
        return increments

    def _scanned_stages(self, increment, t0, dt, y0_flat, h2_dfdt, solve_w, first):
        """The stages u_2 .. u_s in one ``lax.scan`` over the tableau's rows: one copy of
        the vector field in the compiled step (the default; the window solve compiles in
        about 60 % of the time, each step a few per cent slower: docs/numerics.md)."""
        tableau, dtype = self.tableau, y0_flat.dtype

        def stage(increments, coefficients):
            index, a_row, c_row, node, time_weight = coefficients
            y_stage = y0_flat + a_row @ increments
            rhs = increment(t0 + node * dt, y_stage) + c_row @ increments
            u = solve_w(rhs + time_weight * h2_dfdt)
            return increments.at[index].set(u), None

        increments = jnp.zeros((tableau.stages, y0_flat.size), dtype).at[0].set(first)
        coefficients = (
            jnp.arange(1, tableau.stages),
            jnp.asarray(tableau.a[1:], dtype),
            jnp.asarray(tableau.c[1:], dtype),
            jnp.asarray(tableau.nodes[1:], dtype),
            jnp.asarray(tableau.time_weights[1:], dtype),
        )
        increments, _ = jax.lax.scan(stage, increments, coefficients)
        return list(increments)


class Rodas4(AbstractRosenbrock):
    """RODAS of Hairer & Wanner: order 4, embedded order 3, 6 stages, L-stable,
    dense output of order 3 (see module doc)."""

    tableau: ClassVar[RosenbrockTableau] = RODAS4_TABLEAU


class Rodas5P(AbstractRosenbrock):
    """Rodas5P of Steinebach (2023): order 5, embedded order 4, 8 stages, L-stable,
    dense output of order 4 (see module doc)."""

    tableau: ClassVar[RosenbrockTableau] = RODAS5P_TABLEAU
