"""Window-quantity derivatives of tests/test_window_gradients.py, run in a child process.

``python _window_gradients_child.py OUT.npz`` writes the batched values (the base point
and central-difference shifts of all seven parameters), forward-mode derivatives
(``jax.jvp``, batched over the directions) and the reverse-mode gradient
(``jax.grad``). A fresh process: twice, in a pytest-xdist worker that had run other
modules first, the batched solve waited forever on XLA:CPU's completion of its own
execution, with no thread computing. That never happened in a process of its own. The
test then fails on a timeout instead of hanging the suite.
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np
from test_window_gradients import PARAMETERS, STEP, quantity


def derivatives():
    n = len(PARAMETERS)
    x0 = jnp.zeros(n)
    shifts = STEP * np.eye(n)
    points = jnp.concatenate([x0[None], x0 + shifts, x0 - shifts])
    values = jax.jit(jax.vmap(quantity))(points)  # vmap: the batched solve
    central = (values[1:n + 1] - values[n + 1:]) / (2 * STEP)
    forward = jax.jit(jax.vmap(lambda d: jax.jvp(lambda x: quantity(x, "forward"),
                                                 (x0,), (d,))[1]))(jnp.eye(n))
    reverse = jax.jit(jax.grad(quantity))(x0)
    return values[0], np.asarray(central), np.asarray(forward), np.asarray(reverse)


if __name__ == "__main__":
    value, central, forward, reverse = derivatives()
    np.savez(sys.argv[1], value=np.asarray(value), central=central, forward=forward,
             reverse=reverse)
