"""Products by the blocks of a known zero pattern (rotorjax.dynamics.row_blocks) and the
run-up system's use of them (``RunUpSystem.product_patterns``).

The blocked product must be the dense product (the same sums without their zero terms)
under jit, vmap and grad; a system built with patterns must have the right-hand side and
Jacobian of the same system with dense products; a batch's patterns must cover every
member; and a system whose matrices gained a nonzero outside its patterns is refused.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import small_turbocharger

from rotorjax.dynamics.row_blocks import RowBlocks, nonzero_pattern
from rotorjax.dynamics.speed import LinearRamp
from rotorjax.dynamics.sweep import batched_systems, take
from rotorjax.dynamics.system import build_system, check_product_patterns

PROFILE = LinearRamp(0.0, 3500.0, 10.0)


def sparse_matrix(seed=0, shape=(23, 17)):
    """A matrix with dense row bands, zero rows and scattered entries."""
    rng = np.random.default_rng(seed)
    m, n = shape
    mask = rng.random(shape) < 0.15
    mask[2:9, 3:11] = True
    mask[12:15] = False
    mask[:, 5] = False
    return np.where(mask, rng.standard_normal(shape), 0.0)


def test_blocked_product_is_the_dense_product_under_jit_vmap_and_grad():
    matrix = sparse_matrix()
    pattern = RowBlocks.of(matrix != 0)
    assert pattern.covers(matrix != 0)
    assert pattern.multiply_adds < matrix.size  # the zeros are left out
    covered = np.zeros(matrix.shape, bool)
    for start, stop, columns in pattern.groups:  # contiguous groups covering every row
        covered[start:stop, list(columns)] = True
    assert [g[0] for g in pattern.groups] == [0] + [g[1] for g in pattern.groups[:-1]]
    assert pattern.groups[-1][1] == matrix.shape[0]
    assert not covered[:, 5].any() and not covered[12:15].any()

    x = np.random.default_rng(1).standard_normal(matrix.shape[1])

    def product(matrix, x):
        return pattern.matvec(pattern.blocks(matrix), x)

    np.testing.assert_allclose(jax.jit(product)(matrix, x), matrix @ x, rtol=1e-13,
                               atol=1e-14)
    batch = np.random.default_rng(2).standard_normal((4, matrix.shape[1]))
    np.testing.assert_allclose(jax.vmap(product, in_axes=(None, 0))(matrix, batch),
                               batch @ matrix.T, rtol=1e-13, atol=1e-14)
    weights = np.random.default_rng(3).standard_normal(matrix.shape[0])
    grad_x = jax.grad(lambda x: weights @ product(matrix, x))(x)
    np.testing.assert_allclose(grad_x, matrix.T @ weights, rtol=1e-13, atol=1e-14)
    # the derivative in the matrix lives on the pattern: outer(w, x) there, zero elsewhere
    grad_m = jax.grad(lambda a: weights @ product(a, x))(matrix)
    np.testing.assert_allclose(grad_m, np.where(covered, np.outer(weights, x), 0.0),
                               rtol=1e-13, atol=1e-14)
    # the dense pattern is one group: the plain product
    dense = RowBlocks.dense(matrix.shape)
    assert len(dense.groups) == 1 and dense.multiply_adds == matrix.size
    np.testing.assert_allclose(dense.matvec(dense.blocks(matrix), x), matrix @ x,
                               rtol=1e-13, atol=1e-14)


def test_group_cost_trades_groups_against_multiply_adds():
    matrix = sparse_matrix(seed=4, shape=(40, 30))
    cheap, dear = RowBlocks.of(matrix != 0, group_cost=1), RowBlocks.of(matrix != 0,
                                                                        group_cost=1e6)
    assert len(cheap.groups) > len(dear.groups)
    assert cheap.multiply_adds < dear.multiply_adds
    # a prohibitive group cost leaves one group of the used columns (plus zero runs)
    assert sum(1 for g in dear.groups if g[2]) == 1
    assert not RowBlocks.of(np.zeros((3, 4), bool)).multiply_adds
    union = nonzero_pattern(np.stack([matrix, np.roll(matrix, 1, axis=0)]))
    np.testing.assert_array_equal(union, (matrix != 0) | (np.roll(matrix, 1, axis=0) != 0))


@pytest.fixture(scope="module")
def system():
    return build_system(small_turbocharger(unbalance=3e-7))


def test_a_built_system_multiplies_by_blocks_and_equals_its_dense_self(system):
    patterns = system.product_patterns
    assert patterns is not None
    assert patterns.stacked.multiply_adds < np.prod(patterns.stacked.shape) / 2
    assert len(patterns.input_columns) < system.layout.size
    dense = dataclasses.replace(system, product_patterns=None)
    x = 0.3 * np.random.default_rng(0).standard_normal(system.layout.size)
    x[system.layout.slices()["w_ring"]] = 2.0
    x = jnp.asarray(x)
    for t in (0.7, 2.3):
        np.testing.assert_allclose(system.vector_field(t, x, PROFILE),
                                   dense.vector_field(t, x, PROFILE), rtol=1e-12, atol=1e-12)
        for got, want in zip(system.prepared().linearise(t, x, PROFILE),
                             dense.linearise(t, x, PROFILE), strict=True):
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-10)
    # under jit, vmap over states and grad over a state entry
    xs = jnp.stack([x, 0.5 * x])
    field = jax.jit(jax.vmap(lambda y: system.vector_field(1.0, y, PROFILE)))
    np.testing.assert_allclose(field(xs), jax.vmap(
        lambda y: dense.vector_field(1.0, y, PROFILE))(xs), rtol=1e-12, atol=1e-12)
    gradient = jax.grad(lambda y: system.vector_field(1.0, y, PROFILE).sum())(x)
    np.testing.assert_allclose(gradient, jax.grad(
        lambda y: dense.vector_field(1.0, y, PROFILE).sum())(x), rtol=1e-12, atol=1e-12)


def test_a_build_under_a_transform_has_dense_products_and_a_batch_the_union():
    model = small_turbocharger(unbalance=3e-7)
    seen = []  # the patterns are static: seen while tracing

    @eqx.filter_jit
    def traced(model):
        system = build_system(model)
        seen.append(system.product_patterns)
        return system.vector_field(0.5, system.initial_state(), PROFILE)

    traced(model)
    assert seen == [None]
    systems = batched_systems(model, ["bearings.inner.viscosity"], [[5e-3], [7e-3]])
    assert systems.product_patterns is not None
    for k in range(2):
        check_product_patterns(take(systems, k))  # each member inside the batch's patterns
    assert systems.product_patterns == build_system(model).product_patterns


def test_a_system_changed_outside_its_patterns_is_refused(system):
    from rotorjax.dynamics.solve import solve_window

    Q = np.asarray(system.kernel_output_map).copy()
    Q[0, 0] = 1.0  # a kinematic row: always zero in a build
    changed = eqx.tree_at(lambda s: s.kernel_output_map, system, jnp.asarray(Q))
    with pytest.raises(ValueError, match="outside the zero patterns"):
        check_product_patterns(changed)
    y0 = system.initial_state()
    with pytest.raises(ValueError, match="build it again"):
        solve_window(changed, PROFILE, y0, 0.0, 1e-4, jnp.array([1e-4]))
    check_product_patterns(system)  # the system as built passes
