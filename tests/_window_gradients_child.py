"""Window-quantity derivatives of tests/test_window_gradients.py, run in a child process.

``python _window_gradients_child.py OUT.npz`` writes the values (the base point and
central-difference shifts of all seven parameters), forward-mode derivatives
(``jax.jvp``, batched over the directions; the values are the primal outputs of the
same batch) and the reverse-mode gradient (``jax.grad``). A fresh process: twice, in a
pytest-xdist worker that had run other modules first, the batched solve waited forever
on XLA:CPU's completion of its own execution, with no thread computing. That never
happened in a process of its own. The test then fails on a timeout instead of hanging
the suite.
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np
from test_window_gradients import PARAMETERS, STEP, quantity


def derivatives():
    """One batched forward-mode program gives the values and the forward derivatives:
    rows ``0..n-1`` are the base point with tangent ``e_k`` (its value and the forward
    derivatives), rows ``n..3n-1`` the central-difference shifts, of which only the
    values (the primal outputs) are used. The primal of ``jax.jvp`` is the solve
    itself (the same steps and film forces as a plain evaluation; the tangents ride
    along and do not feed back into it), so the differences stay independent of the
    derivative rules that the two modes are checked for; one compile fewer than a
    separate batch of values (18 s of 95 s, single process)."""
    n = len(PARAMETERS)
    x0 = jnp.zeros(n)
    shifts = STEP * np.eye(n)
    points = jnp.concatenate([jnp.broadcast_to(x0, (n, n)), x0 + shifts, x0 - shifts])
    tangents = jnp.concatenate([jnp.eye(n)] * 3)

    def value_and_tangent(x, d):
        return jax.jvp(lambda x: quantity(x, "forward"), (x,), (d,))

    values, tangents_out = jax.jit(jax.vmap(value_and_tangent))(points, tangents)
    central = (values[n:2 * n] - values[2 * n:]) / (2 * STEP)
    forward = tangents_out[:n]
    reverse = jax.jit(jax.grad(quantity))(x0)
    return values[0], np.asarray(central), np.asarray(forward), np.asarray(reverse)


if __name__ == "__main__":
    value, central, forward, reverse = derivatives()
    np.savez(sys.argv[1], value=np.asarray(value), central=central, forward=forward,
             reverse=reverse)
