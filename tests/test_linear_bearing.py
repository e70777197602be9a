import jax
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.model.linear_bearing import support_matrices

NAMES = ("x0", "y0", "rx0", "ry0", "x1", "y1", "rx1", "ry1")


def test_coefficients_are_placed_on_the_named_dofs():
    bearing = rj.LinearBearing(node=1, kxx=1.0, kxy=2.0, kyx=3.0, kyy=4.0,
                               cxx=5.0, cxy=6.0, cyx=7.0, cyy=8.0)
    K, C = support_matrices([bearing], NAMES)
    np.testing.assert_array_equal(K[4:6, 4:6], [[1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(C[4:6, 4:6], [[5.0, 6.0], [7.0, 8.0]])
    assert np.count_nonzero(K) == 4 and np.count_nonzero(C) == 4
    K2, _ = support_matrices([bearing, bearing], NAMES)
    np.testing.assert_array_equal(K2, 2 * K)
    K0, C0 = support_matrices((), NAMES)
    assert K0.shape == (8, 8) and not np.any(K0) and not np.any(C0)


def test_missing_node_names_the_support():
    with pytest.raises(ValueError, match=r"supports\[1\].node = 4.*x4, y4"):
        support_matrices([rj.LinearBearing(node=0), rj.LinearBearing(node=4)], NAMES)


def test_grad_and_vmap_over_coefficients():
    def trace(k):
        return support_matrices([rj.LinearBearing(node=0, kxx=k, kyy=2 * k)], NAMES)[0].trace()

    assert jax.grad(trace)(1e6) == pytest.approx(3.0)
    np.testing.assert_allclose(jax.vmap(trace)(np.array([1.0, 2.0])), [3.0, 6.0])
