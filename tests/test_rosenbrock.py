"""Rosenbrock solvers (rotorjax.dynamics.rosenbrock): coefficients, accuracy, diffrax API.

The tableau tests recover the Rosenbrock method (alpha_ij, gamma_ij, b_i) from the
transformed coefficients and check the order conditions of Hairer & Wanner, Solving
ODEs II, Sec. IV.7, for every rooted tree (elementary weights of a Rosenbrock method:
a single child enters through alpha + Gamma, several children through alpha).
"""

import math

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import rotorjax  # noqa: F401
from rotorjax.dynamics import rosenbrock
from rotorjax.dynamics.root_finder import ConvergingChord
from rotorjax.dynamics.rosenbrock import (
    RODAS4_TABLEAU,
    RODAS5P_TABLEAU,
    Rodas4,
    Rodas5P,
    RosenbrockTableau,
)

# ---------------------------------------------------------------- order conditions


def _grow(tree):
    """All rooted trees with one node more than ``tree`` (canonical: sorted children)."""
    grown = {tuple(sorted(tree + ((),)))}
    for i, child in enumerate(tree):
        for bigger in _grow(child):
            grown.add(tuple(sorted(tree[:i] + (bigger,) + tree[i + 1:])))
    return grown


def _trees(max_order):
    trees = {1: {()}}
    for n in range(2, max_order + 1):
        trees[n] = set().union(*(_grow(t) for t in trees[n - 1]))
    return trees


def _tree_order(tree):
    return 1 + sum(_tree_order(c) for c in tree)


def _density(tree):
    return _tree_order(tree) * math.prod(_density(c) for c in tree)


def _method(tableau):
    """(alpha, Gamma, b, b_embedded) of the Rosenbrock method behind ``tableau``."""
    gamma_matrix = np.linalg.inv(np.eye(tableau.stages) / tableau.gamma - tableau.c)
    alpha = tableau.a @ gamma_matrix
    b = tableau.solution_weights @ gamma_matrix
    b_embedded = (tableau.solution_weights - tableau.error_weights) @ gamma_matrix
    return alpha, gamma_matrix, b, b_embedded


def _stage_weights(tree, alpha, beta):
    if not tree:
        return np.ones(alpha.shape[0])
    if len(tree) == 1:
        return beta @ _stage_weights(tree[0], alpha, beta)
    return np.prod([alpha @ _stage_weights(c, alpha, beta) for c in tree], axis=0)


def _order_defects(weights, alpha, beta, max_order, theta=1.0):
    """Largest |sum_i b_i Phi_i(t) - theta^|t| / gamma(t)| per order |t|."""
    return {
        n: max(abs(weights @ _stage_weights(t, alpha, beta) - theta**n / _density(t))
               for t in trees)
        for n, trees in _trees(max_order).items()
    }


def _dense_solution_weights(tableau, theta):
    correction = np.zeros(tableau.stages)
    for row in tableau.dense_weights[::-1]:
        correction = row + theta * correction
    return theta * tableau.solution_weights + theta * (1 - theta) * correction


@pytest.mark.parametrize("tableau, dense_order", [(RODAS4_TABLEAU, 3), (RODAS5P_TABLEAU, 4)])
def test_tableau_order_conditions_and_l_stability(tableau, dense_order):
    p = tableau.order
    alpha, gamma_matrix, b, b_embedded = _method(tableau)
    beta = alpha + gamma_matrix
    np.testing.assert_allclose(alpha.sum(axis=1), tableau.nodes, atol=1e-13)
    np.testing.assert_allclose(gamma_matrix.sum(axis=1), tableau.time_weights, atol=1e-13)

    solution = _order_defects(b, alpha, beta, p + 1)
    assert max(solution[n] for n in range(1, p + 1)) < 1e-12
    assert solution[p + 1] > 1e-3  # order exactly p
    embedded = _order_defects(b_embedded, alpha, beta, p)
    assert max(embedded[n] for n in range(1, p)) < 1e-12
    assert embedded[p] > 1e-3  # order exactly p - 1: the estimate is O(h^p)
    for theta in (0.2, 0.5, 0.9):
        dense_weights = _dense_solution_weights(tableau, theta) @ gamma_matrix
        dense = _order_defects(dense_weights, alpha, beta, dense_order + 1, theta)
        assert max(dense[n] for n in range(1, dense_order + 1)) < 1e-12
        assert dense[dense_order + 1] > 1e-5

    # Stability function R(z) = 1 + z b^T (I - z beta)^-1 1 (HW IV.7): poles at 1/gamma
    # > 0, |R| <= 1 on the imaginary axis (A-stable), R(inf) = 0 (L-stable), also for
    # the embedded method.
    ones = np.ones(tableau.stages)
    for weights in (b, b_embedded):
        assert abs(1 - weights @ np.linalg.solve(beta, ones)) < 1e-12
        for omega in np.concatenate([-np.logspace(-3, 6, 400), np.logspace(-3, 6, 400)]):
            z = 1j * omega
            r = 1 + z * weights @ np.linalg.solve(np.eye(tableau.stages) - z * beta, ones)
            assert abs(r) <= 1 + 1e-12


def test_tableau_rejects_malformed_coefficients():
    fields = {k: getattr(RODAS4_TABLEAU, k) for k in RODAS4_TABLEAU.__dataclass_fields__}
    with pytest.raises(ValueError, match="RosenbrockTableau.a"):
        RosenbrockTableau(**{**fields, "a": fields["a"] + np.eye(6)})
    with pytest.raises(ValueError, match="RosenbrockTableau.time_weights"):
        RosenbrockTableau(**{**fields, "time_weights": fields["time_weights"][:5]})


# ---------------------------------------------------------- fixed-step convergence


def _nonautonomous(t, y, args):
    return jnp.stack([-2.0 * t * y[0] ** 2, jnp.cos(t) * y[1]])


def _nonautonomous_exact(t):
    return np.stack([1.0 / (1.0 + t**2), np.exp(np.sin(t))], axis=-1)


@pytest.mark.parametrize("solver", [Rodas4(), Rodas5P()])
def test_fixed_step_convergence_order_on_nonautonomous_problem(solver):
    # y0' = -2 t y0^2, y1' = cos(t) y1: the df/dt term matters (without it the order
    # drops). Dense output at the midpoints of ten steps after t = 1 converges at the
    # same rate (its local error is O(h^p)).
    @eqx.filter_jit
    def solve(dt, ts):
        saveat = dfx.SaveAt(ts=ts, t1=True)
        return dfx.diffeqsolve(
            dfx.ODETerm(_nonautonomous), solver, 0.0, 2.0, dt, jnp.array([1.0, 1.0]),
            stepsize_controller=dfx.ConstantStepSize(), saveat=saveat, max_steps=200,
        )

    end_errors, dense_errors = [], []
    for steps in (20, 40, 80):
        dt = 2.0 / steps
        ts = 1.0 + (np.arange(10) + 0.5) * dt
        sol = solve(jnp.array(dt), jnp.asarray(ts))
        end_errors.append(np.abs(np.asarray(sol.ys[-1]) - _nonautonomous_exact(2.0)).max())
        dense_errors.append(np.abs(np.asarray(sol.ys[:-1]) - _nonautonomous_exact(ts)).max())
    p = solver.order(None)
    for errors in (end_errors, dense_errors):
        rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
        assert np.all((p - 0.7 < rates) & (rates < p + 1.0)), errors


# ------------------------------------------------------------------ stiff problems


def _van_der_pol(t, y, mu):
    return jnp.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


def test_stiff_van_der_pol_agrees_with_radau_and_kvaerno5():
    mu, t_end = 1000.0, 3000.0
    ts = np.linspace(100.0, t_end, 30)

    @eqx.filter_jit
    def solve(solver):
        return dfx.diffeqsolve(
            dfx.ODETerm(_van_der_pol), solver, 0.0, t_end, 1e-6, jnp.array([2.0, 0.0]),
            args=mu, stepsize_controller=dfx.PIDController(rtol=1e-6, atol=1e-9),
            saveat=dfx.SaveAt(ts=jnp.asarray(ts)), max_steps=20_000,
        )

    rodas = solve(Rodas5P())
    kvaerno = solve(dfx.Kvaerno5(root_finder=ConvergingChord(rtol=1e-6, atol=1e-9)))
    radau = solve_ivp(
        lambda t, y: [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, t_end), [2.0, 0.0],
        method="Radau", rtol=1e-8, atol=1e-11, t_eval=ts,
        jac=lambda t, y: [[0.0, 1.0], [-2 * mu * y[0] * y[1] - 1, mu * (1 - y[0] ** 2)]],
    )
    assert radau.success
    # The Rosenbrock solution is closer to the reference than Kvaerno5 at equal
    # tolerances (Kvaerno5 differs by ~3e-4 relative in y1 = y').
    np.testing.assert_allclose(np.asarray(rodas.ys), radau.y.T, rtol=1e-4)
    np.testing.assert_allclose(np.asarray(rodas.ys), np.asarray(kvaerno.ys), rtol=1e-3)
    assert int(rodas.stats["num_steps"]) < 3 * int(kvaerno.stats["num_steps"])


# --------------------------------------------------------------- the diffrax API


def test_subsaveat_fn_and_event_with_root_find():
    # y' = -y: the event y0 = 0.5 lies at t = ln 2; SubSaveAt(fn) samples y0^2.
    def decay(t, y, args):
        return -y

    ts = jnp.linspace(0.1, 0.6, 6)
    saveat = dfx.SaveAt(subs=[
        dfx.SubSaveAt(ts=ts, fn=lambda t, y, args: y[0] ** 2),
        dfx.SubSaveAt(t1=True),
    ])
    event = dfx.Event(lambda t, y, args, **kw: y[0] - 0.5,
                      root_finder=optx.Newton(rtol=1e-12, atol=1e-12))
    sol = dfx.diffeqsolve(
        dfx.ODETerm(decay), Rodas5P(), 0.0, 5.0, 0.05, jnp.array([1.0, 2.0]),
        stepsize_controller=dfx.PIDController(rtol=1e-8, atol=1e-10), saveat=saveat,
        event=event,
    )
    squares, (t_end, y_end) = sol.ys[0], (sol.ts[1][0], sol.ys[1][0])
    assert sol.result == dfx.RESULTS.event_occurred
    np.testing.assert_allclose(float(t_end), np.log(2.0), rtol=1e-7)
    np.testing.assert_allclose(np.asarray(y_end), [0.5, 1.0], rtol=1e-7)
    np.testing.assert_allclose(np.asarray(squares), np.exp(-2 * np.asarray(ts)), rtol=1e-7)


class _ForcedLinear(eqx.Module):
    """y' = A y + p'(t) - A p(t), so y(t) = expm(A t) (y0 - p(0)) + p(t), with a smooth,
    time-dependent p; A = V diag(eigenvalues) V^-1 is non-normal."""

    matrix: jnp.ndarray

    @staticmethod
    def particular(t, xp=jnp):
        return xp.stack([xp.sin(3 * t), xp.cos(2 * t), t**2, xp.exp(-t)])

    @staticmethod
    def particular_rate(t):
        return jnp.stack([3 * jnp.cos(3 * t), -2 * jnp.sin(2 * t), 2 * t, -jnp.exp(-t)])

    def __call__(self, t, y, args):
        return self.matrix @ (y - self.particular(t)) + self.particular_rate(t)


_Y0 = np.array([1.0, -1.0, 0.5, 2.0])
_BASIS = np.eye(4) + 0.3 * np.random.default_rng(0).standard_normal((4, 4))
_TS = np.linspace(0.05, 1.0, 20)


def _forced_linear_exact(eigenvalues, t):
    matrix = _BASIS @ np.diag(eigenvalues) @ np.linalg.inv(_BASIS)
    particular = _ForcedLinear.particular
    return expm(matrix * t) @ (_Y0 - particular(0.0, np)) + particular(t, np)


def _solve_forced_linear(eigenvalues):
    basis = jnp.asarray(_BASIS)
    matrix = basis @ jnp.diag(eigenvalues) @ jnp.linalg.inv(basis)
    sol = dfx.diffeqsolve(
        dfx.ODETerm(_ForcedLinear(matrix)), Rodas5P(), 0.0, 1.0, None, jnp.asarray(_Y0),
        stepsize_controller=dfx.PIDController(rtol=1e-10, atol=1e-12),
        saveat=dfx.SaveAt(ts=jnp.asarray(_TS)), max_steps=4000, adjoint=dfx.ForwardMode(),
    )
    return sol.ys, sol.stats["num_steps"]


_DIRECTION = np.array([0.0, 0.0, 1.0, 0.0])  # d / d lambda_3 (the slow mode)
_STEP = 1e-3


@pytest.fixture(scope="module")
def forced_linear_batch():
    """One compiled solve: jit(vmap(jvp(diffeqsolve))) over a batch of eigenvalue sets,
    three stiffnesses of the fastest mode and lambda_3 -/+ _STEP (finite differences)."""
    base = np.array([-1e6, -2e3, -1.0, -0.5])
    eigenvalues = np.stack([base, base, base, base - _STEP * _DIRECTION,
                            base + _STEP * _DIRECTION])
    eigenvalues[1:3, 0] = [-3e4, -500.0]

    def solve_with_tangent(lam):
        return jax.jvp(_solve_forced_linear, (lam,), (jnp.asarray(_DIRECTION),))

    (ys, num_steps), (tangents, _) = jax.jit(jax.vmap(solve_with_tangent))(
        jnp.asarray(eigenvalues))
    return eigenvalues, np.asarray(ys), np.asarray(num_steps), np.asarray(tangents)


def test_stiff_forced_linear_system_batched_matches_matrix_exponential(forced_linear_batch):
    # vmap over the eigenvalues (parameters), jit, dense output at _TS; the
    # time-dependent forcing checks the df/dt term on stiff modes.
    eigenvalues, ys, num_steps, _ = forced_linear_batch
    for lam, y in zip(eigenvalues, ys):
        exact = np.stack([_forced_linear_exact(lam, t) for t in _TS])
        np.testing.assert_allclose(y, exact, rtol=1e-8, atol=1e-10)
    # Rodas5P keeps its order on stiff forced modes (Prothero-Robinson problems): ~380
    # steps at rtol 1e-10; at rtol 1e-8, 150 steps (Kvaerno5: 272; RODAS4: ~1400).
    assert int(num_steps.max()) < 600


def test_forward_mode_derivative_matches_finite_differences(forced_linear_batch):
    # jvp through diffeqsolve (ForwardMode) vs central differences of the batch. Each
    # perturbed solve picks its own steps: difference noise ~ rtol / _STEP.
    _, ys, _, tangents = forced_linear_batch
    central = (ys[4] - ys[3]) / (2 * _STEP)
    assert np.abs(tangents[0]).max() > 1e-2  # a derivative that can fail
    np.testing.assert_allclose(tangents[0], central, rtol=1e-5, atol=1e-6)


def test_registered_in_solver_settings():
    from rotorjax.dynamics.solve import SolverSettings

    assert isinstance(SolverSettings(solver="Rodas5P").make_solver(), Rodas5P)
    assert isinstance(SolverSettings(solver="Rodas4").make_solver(), Rodas4)
    assert SolverSettings().solver == "Rodas5P"  # the default run-up solver


# ------------------------------------------------- a term that supplies its Jacobian


def _van_der_pol_linearised(t, y, mu):
    """(f, df/dy, df/dt) of the Van der Pol field, by hand."""
    f = _van_der_pol(t, y, mu)
    jac = jnp.array([[0.0, 1.0], [-2.0 * mu * y[0] * y[1] - 1.0, mu * (1.0 - y[0] ** 2)]])
    return f, jac, jnp.zeros(2)


def _nonautonomous_linearised(t, y, args):
    f = _nonautonomous(t, y, args)
    jac = jnp.array([[-4.0 * t * y[0], 0.0], [0.0, jnp.cos(t)]])
    return f, jac, jnp.array([-2.0 * y[0] ** 2, -jnp.sin(t) * y[1]])


@pytest.mark.parametrize("field, linearised, y0, args, t1", [
    (_van_der_pol, _van_der_pol_linearised, [2.0, 0.0], 1000.0, 3000.0),
    (_nonautonomous, _nonautonomous_linearised, [1.0, 1.0], None, 2.0),
])
def test_linearised_term_takes_the_same_steps_as_the_automatic_jacobian(field, linearised, y0,
                                                                        args, t1):
    """A LinearisedODETerm (hand-written Jacobian and df/dt) is the same method: the
    same accepted and rejected steps and the same solution as jax.jacfwd of the field,
    under jit and vmap; and forward-mode derivatives through it agree."""
    from rotorjax.dynamics.rosenbrock import LinearisedODETerm

    def solve(term, y_start):
        return dfx.diffeqsolve(
            term, Rodas5P(), 0.0, t1, None, y_start, args=args,
            stepsize_controller=dfx.PIDController(rtol=1e-7, atol=1e-9),
            saveat=dfx.SaveAt(t1=True), max_steps=100_000, adjoint=dfx.ForwardMode())

    starts = jnp.asarray([y0, [1.1 * y0[0], y0[1]]])
    auto = jax.jit(jax.vmap(lambda y: solve(dfx.ODETerm(field), y)))(starts)
    own = jax.jit(jax.vmap(lambda y: solve(LinearisedODETerm(field, linearised), y)))(starts)
    np.testing.assert_array_equal(own.stats["num_steps"], auto.stats["num_steps"])
    np.testing.assert_allclose(own.ys, auto.ys, rtol=1e-9, atol=1e-12)
    assert int(auto.stats["num_steps"][0]) > 20

    def end(term):
        return lambda y: solve(term, y).ys[-1, 0]
    direction = jnp.array([1.0, 0.0])
    d_auto = jax.jvp(end(dfx.ODETerm(field)), (starts[0],), (direction,))[1]
    d_own = jax.jvp(end(LinearisedODETerm(field, linearised)), (starts[0],), (direction,))[1]
    np.testing.assert_allclose(d_own, d_auto, rtol=1e-6, atol=1e-9)


def test_unrolled_and_scanned_stages_give_the_same_steps():
    def solve(solver):
        return dfx.diffeqsolve(
            dfx.ODETerm(_van_der_pol), solver, 0.0, 3000.0, None, jnp.array([2.0, 0.0]),
            args=1000.0, stepsize_controller=dfx.PIDController(rtol=1e-7, atol=1e-9),
            saveat=dfx.SaveAt(t1=True), max_steps=100_000)

    unrolled, scanned = solve(Rodas5P(unroll_stages=True)), solve(Rodas5P())
    assert int(unrolled.stats["num_steps"]) == int(scanned.stats["num_steps"])
    np.testing.assert_allclose(unrolled.ys, scanned.ys, rtol=1e-10)


# _w_solver's paths by size (rotorjax.dynamics.rosenbrock): up to
# EXPLICIT_INVERSE_MAX_SIZE unknowns after the kinematic elimination an explicit inverse,
# larger ones by blocks where a subsystem's two blocks fit BLOCK_INVERSE_MAX_SIZE, else
# an LU. The code reads both thresholds when it builds a solver, so the cases of the
# large paths lower them and take those paths at 16 x 16 (the 40 x 40 systems they had
# compiled unrolled eliminations of 20 columns for 8-20 s a case); _path_taken checks
# that each case takes the path it names.
DEFAULT = {}
LARGE_AT_16 = {"EXPLICIT_INVERSE_MAX_SIZE": 12, "BLOCK_INVERSE_MAX_SIZE": 9}
_SPIED = {"_kinematic_explicit_factors": "explicit", "_gauss_jordan_inverse": "explicit",
          "_kinematic_block_factors": "blocks", "_block_inverse": "blocks",
          "_kinematic_lu_factors": "lu"}


def _set_limits(monkeypatch, limits):
    for name, value in limits.items():
        monkeypatch.setattr(rosenbrock, name, value)


def _spy(original, path, calls):
    def spy(*args, **kwargs):
        calls.append(path)
        return original(*args, **kwargs)
    return spy


def _path_taken(monkeypatch, n, kinematics, subsystem):
    """The path of _w_factors for an n x n system, "explicit", "blocks" or "lu": the first
    of its solvers that it calls, traced (jax.eval_shape, nothing runs) with spies; none
    of them is the LU of the whole W (jax.scipy.linalg.lu_factor)."""
    calls = []
    with monkeypatch.context() as spies:
        for name, path in _SPIED.items():
            spies.setattr(rosenbrock, name, _spy(getattr(rosenbrock, name), path, calls))
        jax.eval_shape(lambda a: rosenbrock._w_factors(a, 1e-5, 0.21, kinematics, subsystem)[0],
                       jnp.zeros((n, n)))
    return calls[0] if calls else "lu"


@pytest.mark.parametrize("n, z, v, subsystem, limits, paths", [
    # explicit inverse (small), with and without kinematic rows
    (9, np.array([0, 1, 5]), np.array([2, 3, 7]), None, DEFAULT, ("explicit", "explicit")),
    # velocities out of order
    (9, np.array([0, 1, 5]), np.array([7, 3, 2]), None, DEFAULT, ("explicit", "explicit")),
    # LU of the Schur complement (13 > 12) and of the whole W (16 > 12)
    (16, np.arange(0, 3), np.arange(3, 6), None, LARGE_AT_16, ("lu", "lu")),
    # block inverse of the Schur complement (13 = 7 + 6 rows), and of the whole W (16
    # = 7 + 9 rows) without kinematic rows; the block interleaves with the others
    (16, np.arange(0, 3), np.arange(3, 6), np.r_[7:9, 11:16], LARGE_AT_16,
     ("blocks", "blocks")),
])
def test_every_linear_solve_path_solves_the_same_system(n, z, v, subsystem, limits, paths,
                                                        monkeypatch):
    """_w_solver (explicit inverse of the Schur complement of the position rows for small
    systems, by blocks where a subsystem is given, its LU for large ones, and all of them
    without kinematic rows) equals a dense solve of (I / gamma - h J) u = r for a
    Jacobian whose rows z are rate * e_v."""
    from rotorjax.dynamics.rosenbrock import _w_solver

    _set_limits(monkeypatch, limits)
    rng = np.random.default_rng(5)
    rate, h, gamma = 6.3e3, 1e-5, 0.21
    jac = rng.standard_normal((n, n)) * 1e4
    jac[z] = 0.0
    jac[z, v] = rate
    rhs = rng.standard_normal(n)
    w = np.eye(n) / gamma - h * jac
    expected = np.linalg.solve(w, rhs)
    for kinematics, path in zip(((z, v, rate), None), paths, strict=True):
        assert _path_taken(monkeypatch, n, kinematics, subsystem) == path
        solve = jax.jit(_w_solver(jnp.asarray(h * jac), h, gamma, kinematics, subsystem))
        np.testing.assert_allclose(solve(jnp.asarray(rhs)), expected, rtol=1e-9,
                                   atol=1e-12 * np.abs(expected).max())
    with pytest.raises(ValueError, match="must not overlap"):
        _w_solver(jnp.asarray(h * jac), h, gamma, (z, z, rate))
    if subsystem is not None:
        with pytest.raises(ValueError, match="not kinematic"):
            _w_solver(jnp.asarray(h * jac), h, gamma, (z, v, rate), np.r_[0:2, 11:16])


@pytest.mark.parametrize("kinematic", [True, False])
@pytest.mark.parametrize("n, z, v, subsystem, limits, paths", [
    (9, np.array([0, 1, 5]), np.array([7, 3, 2]), None, DEFAULT, ("explicit", "explicit")),
    (16, np.arange(0, 3), np.arange(3, 6), None, LARGE_AT_16, ("lu", "lu")),  # LU
    (16, np.arange(0, 3), np.arange(3, 6), np.r_[7:9, 11:16], LARGE_AT_16,
     ("blocks", "blocks")),  # block inverse
])
def test_every_solve_path_differentiates_as_a_dense_solve_under_jit_vmap(n, z, v, subsystem,
                                                                          limits, paths,
                                                                          kinematic,
                                                                          monkeypatch):
    """The solves of _w_solver carry the derivative of a solve, du = W^-1 (dr + dM u)
    (_solve_of_w), never that of the inverse or the factorisation. It equals JAX's
    derivative of a dense solve with W = I / gamma - M (M = h_jac on the rows o, h rate E
    on the rows z, so the rows z of h_jac do not enter; without kinematic rows M = h_jac)
    with respect to h_jac, h, rate and the right-hand side: forward (one direction, and
    several under vmap, as jax.jacfwd runs them) and reverse, on every path (explicit
    inverse, LU, blocks; with and without kinematic rows)."""
    from rotorjax.dynamics.rosenbrock import _w_solver

    _set_limits(monkeypatch, limits)
    rng = np.random.default_rng(23)
    gamma = 0.21
    h_jac = jnp.asarray(rng.standard_normal((n, n)) * 0.05)
    h, rate, rhs = jnp.asarray(1e-4), jnp.asarray(6.3e3), jnp.asarray(rng.standard_normal(n))
    rows_z = np.isin(np.arange(n), z) if kinematic else np.zeros(n, dtype=bool)
    path = paths[0] if kinematic else paths[1]
    assert _path_taken(monkeypatch, n, (z, v, 6.3e3) if kinematic else None, subsystem) == path

    def dense(h_jac, h, rate, rhs):
        m = jnp.where(rows_z[:, None], jnp.zeros((n, n)).at[z, v].set(h * rate), h_jac)
        return jnp.linalg.solve(jnp.eye(n) / gamma - m, rhs)

    def ours(h_jac, h, rate, rhs):
        return _w_solver(h_jac, h, gamma, (z, v, rate) if kinematic else None, subsystem)(rhs)

    args = (h_jac, h, rate, rhs)
    np.testing.assert_allclose(jax.jit(ours)(*args), dense(*args), rtol=1e-10)
    directions = (jnp.asarray(rng.standard_normal((n, n))), jnp.asarray(2e-5),
                  jnp.asarray(40.0), jnp.asarray(rng.standard_normal(n)))
    forward = jax.jit(lambda a, d: jax.jvp(ours, a, d))  # one program for both tangents
    _, tangent = forward(args, directions)
    _, expected = jax.jvp(dense, args, directions)
    np.testing.assert_allclose(tangent, expected, rtol=1e-8, atol=1e-12)

    def along(d):
        return jax.jvp(ours, args, (d, *directions[1:]))[1]

    several = jax.jit(jax.vmap(along))(jnp.stack([directions[0], -3.0 * directions[0]]))
    np.testing.assert_allclose(several[0], tangent, rtol=1e-12)
    without_h_jac = forward(args, (0.0 * h_jac, *directions[1:]))[1]  # outside the batch
    np.testing.assert_allclose(several[1], -3.0 * several[0] + 4.0 * without_h_jac,
                               rtol=1e-8, atol=1e-12)
    weights = jnp.asarray(rng.standard_normal(n))
    grads = jax.jit(jax.grad(lambda *a: weights @ ours(*a), argnums=(0, 1, 2, 3)))(*args)
    want = jax.grad(lambda *a: weights @ dense(*a), argnums=(0, 1, 2, 3))(*args)
    for got, w in zip(grads, want):
        np.testing.assert_allclose(got, w, rtol=1e-8, atol=1e-12 * np.abs(w).max())
    if kinematic:
        np.testing.assert_array_equal(np.asarray(grads[0])[z], 0.0)
    else:
        assert float(grads[2]) == 0.0  # no kinematic rows: the rate does not enter


def _modal_subsystem_system(rng, structured=True):
    """An 18-state Jacobian with kinematic rows: rotor positions 0-2 (velocities 8-10),
    two other rows 11-12, and a modal subsystem of five oscillators (positions 3-7,
    velocities 13-17) whose velocity rows are diagonals plus two input columns U (a
    DiagonalSubsystem); ``structured=False`` adds a term outside U's span."""
    n, rate = 18, 6.3e3
    z, v, s = np.r_[0:8], np.r_[8:11, 13:18], np.r_[13:18]
    jac = rng.standard_normal((n, n)) * 1e3
    jac[z] = 0.0
    jac[z, v] = rate
    U = rng.standard_normal((5, 2))
    d_v, d_z = -rng.uniform(10.0, 1e3, 5), -rng.uniform(1e3, 1e5, 5)
    jac[np.ix_(s, s)] = np.diag(d_v) + U @ rng.standard_normal((2, 5)) * 1e3
    jac[np.ix_(s, z[3:])] = np.diag(d_z) + U @ rng.standard_normal((2, 5)) * 1e3
    if not structured:
        jac[13, 14] += 5e2
    structure = rosenbrock.DiagonalSubsystem.of(jnp.asarray(U), jnp.asarray(d_v),
                                                jnp.asarray(d_z))
    return jac, (z, v, rate), s, structure


def test_a_modal_subsystem_block_is_inverted_as_a_diagonal_plus_low_rank(monkeypatch):
    """With a DiagonalSubsystem the solver inverts the subsystem's block of the Schur
    complement by Woodbury (one 2 x 2 elimination, then the 5 other rows), never by a
    5-column elimination, and solves the same system as a dense solve, with the
    derivative of one (jvp, grad); where the block is not of that form the answer is
    wrong, so the structure is what the solve uses."""
    from rotorjax.dynamics.rosenbrock import _w_solver

    rng = np.random.default_rng(11)
    h, gamma = 1e-5, 0.21
    jac, kinematics, s, structure = _modal_subsystem_system(rng)
    z, v, rate = kinematics
    rhs = rng.standard_normal(jac.shape[0])

    def dense(h_jac, rhs):
        m = h_jac.at[z].set(0.0).at[z, v].set(h * rate)
        return jnp.linalg.solve(jnp.eye(h_jac.shape[0]) / gamma - m, rhs)

    sizes, woodbury = [], []
    with monkeypatch.context() as spies:
        spies.setattr(rosenbrock, "_gauss_jordan_inverse",
                      _spy_sizes(rosenbrock._gauss_jordan_inverse, sizes))
        spies.setattr(rosenbrock, "_diagonal_plus_low_rank_inverse",
                      _spy(rosenbrock._diagonal_plus_low_rank_inverse, "woodbury", woodbury))
        jax.eval_shape(lambda a: _w_solver(a, h, gamma, kinematics, s, structure)(rhs),
                       jnp.zeros(jac.shape))
    assert woodbury == ["woodbury"] and sorted(sizes) == [2, 5]

    def ours(h_jac, rhs):
        return _w_solver(h_jac, h, gamma, kinematics, s, structure)(rhs)

    args = (jnp.asarray(h * jac), jnp.asarray(rhs))
    expected = dense(*args)
    np.testing.assert_allclose(jax.jit(ours)(*args), expected, rtol=1e-9,
                               atol=1e-12 * np.abs(expected).max())
    directions = (jnp.asarray(rng.standard_normal(jac.shape)) * 1e-3,
                  jnp.asarray(rng.standard_normal(rhs.size)))
    np.testing.assert_allclose(jax.jit(lambda a, d: jax.jvp(ours, a, d)[1])(args, directions),
                               jax.jvp(dense, args, directions)[1], rtol=1e-8, atol=1e-12)
    weights = jnp.asarray(rng.standard_normal(rhs.size))
    got = jax.jit(jax.grad(lambda *a: weights @ ours(*a), argnums=(0, 1)))(*args)
    want = jax.grad(lambda *a: weights @ dense(*a), argnums=(0, 1))(*args)
    rows_o = ~np.isin(np.arange(jac.shape[0]), z)  # h_jac's rows z do not enter

    def used(a):
        return np.asarray(a)[rows_o] if a.ndim == 2 else np.asarray(a)

    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(used(g), used(w), rtol=1e-8,
                                   atol=1e-12 * np.abs(w).max())
    broken, *_ = _modal_subsystem_system(np.random.default_rng(11), structured=False)
    wrong = jax.jit(ours)(jnp.asarray(h * broken), jnp.asarray(rhs))
    right = dense(jnp.asarray(h * broken), jnp.asarray(rhs))
    assert np.abs(np.asarray(wrong - right)).max() > 1e-6 * np.abs(np.asarray(right)).max()


def _spy_sizes(original, sizes):
    def spy(matrix):
        sizes.append(matrix.shape[-1])
        return original(matrix)
    return spy


def test_block_inverse_under_jit_vmap_grad():
    """_block_inverse (Gauss-Jordan on a block and on its Schur complement) equals the
    inverse for a block that is not contiguous, also as members of a vmapped batch; its
    derivative is d(A^-1) = -A^-1 dA A^-1, forward and reverse."""
    from rotorjax.dynamics.rosenbrock import _block_inverse

    rng = np.random.default_rng(13)
    n = 11
    first = np.array([1, 2, 3, 7, 8, 10])
    matrices = [5.0 * np.eye(n) + rng.standard_normal((n, n)) for _ in range(3)]
    matrices[1][first[0], first[0]] = 0.0  # the block needs pivoting
    inverse = jax.jit(lambda a: _block_inverse(a, first))
    for matrix in matrices:
        np.testing.assert_allclose(inverse(jnp.asarray(matrix)), np.linalg.inv(matrix),
                                   rtol=1e-9, atol=1e-12)
    batch = jnp.asarray(np.stack(matrices))
    np.testing.assert_allclose(jax.jit(jax.vmap(lambda a: _block_inverse(a, first)))(batch),
                               np.linalg.inv(np.asarray(batch)), rtol=1e-9, atol=1e-12)
    direction = rng.standard_normal((n, n))
    _, tangent = jax.jvp(inverse, (batch[1],), (jnp.asarray(direction),))
    inv = np.linalg.inv(matrices[1])
    np.testing.assert_allclose(tangent, -inv @ direction @ inv, rtol=1e-8, atol=1e-10)
    grad = jax.jit(jax.grad(lambda a: jnp.trace(_block_inverse(a, first))))(batch[0])
    inv = np.linalg.inv(matrices[0])
    np.testing.assert_allclose(grad, -(inv @ inv).T, rtol=1e-8, atol=1e-12)


def test_gauss_jordan_inverse_pivots_under_jit_vmap_grad():
    """Gauss-Jordan with partial pivoting inverts a well-conditioned matrix and one that
    needs pivoting (a zero first pivot, a permutation), also as members of a vmapped
    batch; the derivative is d(A^-1) = -A^-1 dA A^-1."""
    from rotorjax.dynamics.rosenbrock import _gauss_jordan_inverse

    rng = np.random.default_rng(11)
    n = 7
    skew = rng.standard_normal((n, n))
    positive_real = 5.0 * np.eye(n) + 0.5 * (skew - skew.T) + 0.1 * rng.standard_normal((n, n))
    needs_pivoting = rng.standard_normal((n, n))
    needs_pivoting[0, 0] = 0.0
    permutation = np.eye(n)[rng.permutation(n)] * 3.0
    inverse = jax.jit(_gauss_jordan_inverse)
    for matrix in (positive_real, needs_pivoting, permutation):
        np.testing.assert_allclose(inverse(jnp.asarray(matrix)), np.linalg.inv(matrix),
                                   rtol=1e-9, atol=1e-12)
    batch = jnp.asarray(np.stack([positive_real, needs_pivoting, permutation]))
    np.testing.assert_allclose(jax.jit(jax.vmap(_gauss_jordan_inverse))(batch),
                               np.linalg.inv(np.asarray(batch)), rtol=1e-9, atol=1e-12)
    direction = rng.standard_normal((n, n))
    _, tangent = jax.jvp(_gauss_jordan_inverse, (jnp.asarray(needs_pivoting),),
                         (jnp.asarray(direction),))
    inv = np.linalg.inv(needs_pivoting)
    np.testing.assert_allclose(tangent, -inv @ direction @ inv, rtol=1e-8, atol=1e-10)
    grad = jax.grad(lambda a: jnp.trace(_gauss_jordan_inverse(a)))(jnp.asarray(positive_real))
    inv = np.linalg.inv(positive_real)
    np.testing.assert_allclose(grad, -(inv @ inv).T, rtol=1e-8, atol=1e-12)
