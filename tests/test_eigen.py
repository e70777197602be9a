import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

from rotorjax.linalg.eigen import eig, eigh, generalized_eigh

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


def _definite_pair(n, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.normal(size=(2, n, n))
    return jnp.asarray(b @ b.T + n * np.eye(n)), jnp.asarray(a + a.T)


def test_generalized_eigh_values_vectors_and_jvp_match_scipy_and_differences():
    M, K = _definite_pair(6, 11)
    dM, dK = _definite_pair(6, 12)
    omega2, phi = generalized_eigh(M, K)
    np.testing.assert_allclose(omega2, scipy.linalg.eigh(K, M, eigvals_only=True), atol=1e-12)
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(6), atol=1e-12)
    (_, _), (d_omega2, d_phi) = jax.jvp(generalized_eigh, (M, K), (dM, dK))

    def along(h):
        return generalized_eigh(M + h * dM, K + h * dK)

    np.testing.assert_allclose(d_omega2, central_difference(lambda h: along(h)[0], 0.0, 1.0),
                               rtol=1e-7, atol=1e-9)
    # each mass-normalised vector up to its sign: phi_i phi_i^T is sign-free
    def projectors(h):
        vectors = along(h)[1]
        return jnp.einsum("ik,jk->kij", vectors, vectors)

    exact = jnp.einsum("ik,jk->kij", d_phi, phi) + jnp.einsum("ik,jk->kij", phi, d_phi)
    np.testing.assert_allclose(exact, central_difference(projectors, 0.0, 1.0), atol=1e-7)
    # the reverse mode (transpose of the custom JVP) agrees with the forward mode
    grad_m, grad_k = jax.grad(lambda m, k: generalized_eigh(m, k)[0][2], argnums=(0, 1))(M, K)
    directional = jnp.sum(grad_m * dM) + jnp.sum(grad_k * dK)
    assert float(directional) == pytest.approx(float(d_omega2[2]), rel=1e-10)


def test_generalized_eigh_is_finite_at_repeated_roots_and_batches():
    """A repeated root (2, twice): the pair's M-orthogonal projector has an exact
    derivative; vmap(grad) equals per-member grad."""
    M = jnp.diag(jnp.array([1.0, 2.0, 2.0, 3.0]))
    K = M * jnp.array([1.0, 2.0, 2.0, 5.0])
    _, perturbation = _definite_pair(4, 13)

    def pair_projector(x):
        vectors = generalized_eigh(M, K + x * perturbation)[1][:, 1:3]
        return vectors @ vectors.T @ M

    derivative = jax.jit(jax.jacfwd(pair_projector))(0.0)
    np.testing.assert_allclose(derivative, central_difference(pair_projector, 0.0, 1.0, h=1e-7),
                               atol=1e-6)

    def lowest(scale):
        return generalized_eigh(M * scale, K)[0][0]

    scales = jnp.array([1.0, 2.0, 4.0])
    batched = jax.jit(jax.vmap(jax.grad(lowest)))(scales)
    np.testing.assert_allclose(batched, [jax.grad(lowest)(s) for s in scales], rtol=1e-12)
    np.testing.assert_allclose(batched, -1.0 / scales**2, rtol=1e-12)  # omega2 = 1 / scale
