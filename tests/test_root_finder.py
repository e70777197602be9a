"""The corrected chord iteration must cut the step count of a stiff implicit solve.

diffrax 0.7.2's VeryChord stops every implicit stage after two iterations (see
rotorjax/dynamics/root_finder.py). On the stiff van der Pol oscillator (mu = 1000) the
stock root finder needs several times more steps than ConvergingChord for the same
tolerances; if a diffrax release fixes the defect, the first assertion tells.
"""

import diffrax as dfx
import equinox as eqx
import jax.numpy as jnp
import numpy as np

import rotorjax  # noqa: F401
from rotorjax.dynamics.root_finder import ConvergingChord


def _van_der_pol(t, y, mu):
    return jnp.array([y[1], mu * (1.0 - y[0] ** 2) * y[1] - y[0]])


def _solve(root_finder):
    solver = dfx.Kvaerno5(root_finder=root_finder)
    controller = dfx.PIDController(rtol=1e-6, atol=1e-9)
    return dfx.diffeqsolve(
        dfx.ODETerm(_van_der_pol), solver, 0.0, 3000.0, 1e-3, jnp.array([2.0, 0.0]),
        args=1000.0, stepsize_controller=controller, max_steps=100_000, throw=False,
    )


def test_converging_chord_needs_far_fewer_steps_and_agrees():
    stock = eqx.filter_jit(_solve)(dfx.VeryChord(rtol=1e-6, atol=1e-9))
    fixed = eqx.filter_jit(_solve)(ConvergingChord(rtol=1e-6, atol=1e-9))
    assert stock.result == dfx.RESULTS.successful
    assert fixed.result == dfx.RESULTS.successful
    assert int(fixed.stats["num_steps"]) * 4 < int(stock.stats["num_steps"])
    np.testing.assert_allclose(fixed.ys[-1], stock.ys[-1], rtol=1e-4, atol=1e-5)


def test_converging_chord_still_reports_divergence():
    # A Newton-chord iteration on a root-free function diverges and must say so.
    import optimistix as optx

    solver = ConvergingChord(rtol=1e-8, atol=1e-8)
    sol = optx.root_find(lambda y, _: jnp.exp(y) + 1.0 + 0.0 * y, solver, jnp.array(0.0),
                         max_steps=50, throw=False)
    assert sol.result != optx.RESULTS.successful
