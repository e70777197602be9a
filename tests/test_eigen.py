import jax
import jax.numpy as jnp
import numpy as np

from rotorjax.reduction.eigen import eig, eigh

RNG = np.random.default_rng(3)
A_GENERAL = jnp.asarray(RNG.normal(size=(6, 6)))
B = RNG.normal(size=(5, 5))
A_SYMMETRIC = jnp.asarray(B + B.T)
DIRECTION = jnp.asarray(RNG.normal(size=(6, 6)))


def central_difference(f, a, da, h=1e-6):
    return (f(a + h * da) - f(a - h * da)) / (2 * h)


def test_eig_values_and_vectors_and_their_jvp():
    w, v = eig(A_GENERAL)
    np.testing.assert_allclose(A_GENERAL @ v, v * w, atol=1e-12)
    # eigenvalues: jvp against central differences (ordering is stable for small h)
    _, (dw, dv) = jax.jvp(eig, (A_GENERAL,), (DIRECTION,))
    np.testing.assert_allclose(dw, central_difference(lambda a: eig(a)[0], A_GENERAL, DIRECTION),
                               rtol=1e-6, atol=1e-8)
    # eigenvectors: up to normalisation, (A - w) dv + (dA - dw) v = 0
    residual = A_GENERAL @ dv - dv * w + DIRECTION @ v - v * dw
    np.testing.assert_allclose(residual, 0.0, atol=1e-10)


def test_eigh_jvp_and_grad():
    w, v = eigh(A_SYMMETRIC)
    np.testing.assert_allclose(w, np.linalg.eigvalsh(np.asarray(A_SYMMETRIC)), atol=1e-12)
    sym = DIRECTION[:5, :5] + DIRECTION[:5, :5].T
    _, (dw, dv) = jax.jvp(eigh, (A_SYMMETRIC,), (sym,))
    np.testing.assert_allclose(dw, central_difference(lambda a: eigh(a)[0], A_SYMMETRIC, sym),
                               rtol=1e-6, atol=1e-8)
    # the projector v v^T does not depend on the sign LAPACK picks for v
    def projector(a):
        vec = eigh(a)[1][:, 2]
        return jnp.outer(vec, vec)

    np.testing.assert_allclose(jax.jvp(projector, (A_SYMMETRIC,), (sym,))[1],
                               central_difference(projector, A_SYMMETRIC, sym), atol=1e-6)


def test_repeated_eigenvalues_keep_finite_derivatives():
    """An isotropic pair: eigenvalue 2 twice. The derivative of the projector on the whole
    pair is exact; jnp.linalg.eigh would give inf/nan."""
    a = jnp.diag(jnp.array([1.0, 2.0, 2.0, 5.0]))
    perturbation = jnp.asarray(np.random.default_rng(0).normal(size=(4, 4)))
    perturbation = perturbation + perturbation.T

    @jax.jit
    def pair_projector(x):
        vectors = eigh(a + x * perturbation)[1][:, 1:3]
        return vectors @ vectors.T

    derivative = jax.jit(jax.jacfwd(pair_projector))(0.0)
    assert np.all(np.isfinite(derivative))
    np.testing.assert_allclose(derivative, central_difference(pair_projector, 0.0, 1.0, h=1e-7),
                               atol=1e-6)
    grad = jax.grad(lambda x: jnp.sum(eig(a + x * perturbation)[0].real[:2]))(0.0)
    assert np.isfinite(grad)
