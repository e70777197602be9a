"""A chord root finder for implicit Runge-Kutta steps, with a correct termination test.

diffrax 0.7.2's ``VeryChord.terminate`` returns ``nonlinear_divergence`` whenever two
or more iterations have run and the iterate has not yet converged, even when it is
not terminating; optimistix's loop stops on any non-successful result, so every
implicit stage is cut off after two chord iterations and the step is rejected
(docs/numerics.md, "Solvers": about 10x more steps on stiff Van der Pol;
upstream fix: diffrax PR #754 / optimistix PR #230).

``ConvergingChord`` keeps VeryChord's per-step linearisation and its convergence
estimate (Hairer & Wanner, *Solving ODEs II*, Sec. IV.8, eq. 8.10-8.11: a contraction
rate ``theta = |dz_k| / |dz_{k-1}|`` and the error estimate
``theta / (1 - theta) |dz_k| < kappa``) but reports divergence only when the
iteration truly diverges (``theta > 2`` or non-finite), and otherwise iterates on
until it converges or ``root_find_max_steps`` is reached.
"""

import jax.numpy as jnp
import optimistix as optx
from diffrax import VeryChord


def _small(diffsize):
    resolution = 10 ** (2 - jnp.finfo(diffsize.dtype).precision)
    return diffsize < resolution


class ConvergingChord(VeryChord):
    """``diffrax.VeryChord`` whose iteration continues until convergence or true divergence."""

    def terminate(self, fn, y, args, options, state, tags):
        del fn, y, args, options, tags
        at_least_two = state.step >= 2
        rate = state.diffsize / state.diffsize_prev
        error_estimate = state.diffsize * rate / (1 - rate)
        small = _small(state.diffsize)
        diverged = jnp.invert(jnp.isfinite(rate)) | (rate > 2)
        converged = (error_estimate > 0) & (error_estimate < self.kappa)
        terminate = at_least_two & (small | diverged | converged)
        result = optx.RESULTS.where(
            at_least_two & jnp.invert(small) & diverged,
            optx.RESULTS.nonlinear_divergence,
            optx.RESULTS.successful,
        )
        linsolve_failed = state.result != optx.RESULTS.successful
        result = optx.RESULTS.where(linsolve_failed, state.result, result)
        return linsolve_failed | terminate, result
