"""Isotropic linear-elastic material of a shaft."""

import equinox as eqx
from jaxtyping import Array, Float

from rotorjax.model.validation import as_float, require_positive


class Material(eqx.Module):
    """Young's modulus ``E`` [Pa], shear modulus ``G`` [Pa], density ``rho`` [kg/m^3].

    Give either ``G`` or Poisson's ratio ``nu``; the other follows from the isotropic
    relation ``G = E / (2 (1 + nu))``.

    >>> steel = Material(E=211e9, nu=0.3, rho=7810.0)
    >>> round(float(steel.G) / 1e9, 2)
    81.15
    """

    E: Float[Array, ""]
    G: Float[Array, ""]
    rho: Float[Array, ""]

    def __init__(self, E, G=None, rho=None, *, nu=None):
        if (G is None) == (nu is None):
            raise ValueError("Material needs exactly one of G or nu")
        if rho is None:
            raise ValueError("Material.rho (density) is required")
        self.E = as_float(E)
        self.G = self.E / (2.0 * (1.0 + as_float(nu))) if G is None else as_float(G)
        self.rho = as_float(rho)

    def __check_init__(self):
        require_positive("Material.E", self.E)
        require_positive("Material.G", self.G)
        require_positive("Material.rho", self.rho)

    @property
    def nu(self) -> Float[Array, ""]:
        """Poisson's ratio ``E / (2 G) - 1``."""
        return self.E / (2.0 * self.G) - 1.0
