import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj


def test_shear_modulus_from_poisson_ratio():
    steel = rj.Material(E=210e9, nu=0.3, rho=7800.0)
    assert np.isclose(float(steel.G), 210e9 / 2.6)
    assert np.isclose(float(steel.nu), 0.3)
    assert steel.E.dtype == jnp.float64


def test_given_shear_modulus_is_kept():
    steel = rj.Material(E=211e9, G=81.2e9, rho=7810.0)
    assert float(steel.G) == 81.2e9
    assert np.isclose(float(steel.nu), 211 / (2 * 81.2) - 1)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(E=-1.0, G=1.0, rho=1.0), "Material.E"),
        (dict(E=1.0, G=0.0, rho=1.0), "Material.G"),
        (dict(E=1.0, G=1.0, rho=-5.0), "Material.rho"),
        (dict(E=1.0, nu=-1.5, rho=1.0), "Material.G"),
    ],
)
def test_bad_values_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        rj.Material(**kwargs)


def test_needs_exactly_one_of_G_and_nu():
    with pytest.raises(ValueError, match="G or nu"):
        rj.Material(E=1.0, G=1.0, rho=1.0, nu=0.3)
    with pytest.raises(ValueError, match="G or nu"):
        rj.Material(E=1.0, rho=1.0)


def test_transforms_over_material_leaves():
    def shear(nu):
        return rj.Material(E=200e9, nu=nu, rho=7800.0).G

    assert np.isclose(jax.jit(shear)(0.25), 80e9)
    assert jax.vmap(shear)(jnp.array([0.2, 0.3])).shape == (2,)
    assert np.isclose(jax.grad(shear)(0.25), -200e9 / (2 * 1.25**2))
