"""Batched design gradients of the preset housing, run in a child process.

``python _vmap_grad_child.py OUT.npz`` writes ``jax.vmap(jax.grad(...))`` of the
clearance objective of the 162-DOF preset housing (:func:`objective`) for the design
variants :data:`VARIANTS`, the per-variant ``jax.grad`` and central differences. A child process, so that a regression to the XLA:CPU deadlock
of the batched backward pass (docs/gradients.md) fails the test on a timeout instead of
hanging the suite (tests/test_batched_design_gradients.py).
"""

import sys

import jax
import jax.numpy as jnp
import numpy as np

import rotorjax as rj

BAND = (350.0, 450.0)  # around the preset's Mode-in I (371 Hz) and Mode-out I (417 Hz)
NAMES = ("outlet_width_x", "neck_wall")
MODES = ("Mode-in I", "Mode-out I")
VARIANTS = np.array([[0.0, 0.0], [0.05, -0.03], [-0.04, 0.06]])  # log parameter ratios


def objective():
    """The clearance loss of Mode-in I and Mode-out I over two log design ratios."""
    clearance = rj.ClearanceObjective(rj.HousingFrameParams(), BAND, names=NAMES, modes=MODES,
                                      margin_hz=5.0)
    return lambda x: clearance(x)[0]


def gradients(step=2e-4):
    """``vmap(grad(objective))`` over :data:`VARIANTS`, ``grad`` of each variant and the
    central differences of step ``step``, each ``(n_variants, n_names)``."""
    f = objective()
    x = jnp.asarray(VARIANTS)
    batched = jax.jit(jax.vmap(jax.grad(f)))(x)
    value_and_grad = jax.jit(jax.value_and_grad(f))  # one compile for values and grads
    single = jnp.stack([value_and_grad(v)[1] for v in x])
    shifts = step * np.eye(x.shape[1])
    central = [[(value_and_grad(v + s)[0] - value_and_grad(v - s)[0]) / (2 * step)
                for s in shifts] for v in x]
    return {"batched": np.asarray(batched), "single": np.asarray(single),
            "central": np.asarray(central)}


if __name__ == "__main__":
    np.savez(sys.argv[1], **gradients())
