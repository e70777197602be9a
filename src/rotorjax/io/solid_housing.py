"""A solid, housing-like FE model made with scikit-fem (for the example, tests, benchmark).

Stands in for an export from a commercial FE program: a thick-walled tube (the
bearing housing) with a bore along z, meshed with linear tetrahedra, linear elastic
(cast iron by default). Stiffness and consistent mass are assembled by scikit-fem
(Gustafsson and McBain, "scikit-fem: A Python package for finite element assembly",
JOSS 5(52), 2020, 2369; weak forms of ``skfem.models.elasticity``), then handed over
as an :class:`rotorjax.io.fe_import.FEModel` with the node sets a user would export:
the two bore rings at the bearing positions (``bore_compressor``, ``bore_turbine``),
the turbine-end face (``clamp``) and two measurement nodes on top of the tube
(``probe_compressor``, ``probe_turbine``). Needs the optional dependency
``scikit-fem`` (``pip install rotorjax[fe]``).
"""

import numpy as np

from rotorjax.io.fe_import import FEModel, fe_model


def solid_housing_model(n_radial=2, n_around=16, n_axial=16, *, bore_radius=0.012,
                        outer_radius=0.030, length=0.130, shell_z=(0.050, 0.080),
                        youngs=110e9, poisson=0.28, density=7200.0) -> FEModel:
    """The tube's :class:`FEModel`; ``n_*`` node layers radially, around and along z.

    DOFs: ``3 k + (0, 1, 2)`` for node ``k``, about ``3 n_radial n_around n_axial``.
    """
    try:
        import skfem
        from skfem.helpers import dot
        from skfem.models.elasticity import lame_parameters, linear_elasticity
    except ImportError as error:
        raise ImportError("solid_housing_model needs scikit-fem: pip install rotorjax[fe]") \
            from error
    r = np.linspace(bore_radius, outer_radius, n_radial)
    theta = np.linspace(0.0, 2.0 * np.pi, n_around + 1)
    z = np.linspace(0.0, length, n_axial)
    grid = skfem.MeshTet.init_tensor(r, theta, z)
    rr, tt, zz = grid.p
    # rounded (and -0.0 made 0.0) so that the nodes at theta = 0 and 2 pi coincide exactly
    points = np.round(np.stack([rr * np.cos(tt), rr * np.sin(tt), zz]), 12) + 0.0
    mesh = skfem.MeshTet(np.ascontiguousarray(points), np.ascontiguousarray(grid.t))
    mesh = mesh.remove_duplicate_nodes()
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP1()))
    K = skfem.asm(linear_elasticity(*lame_parameters(youngs, poisson)), basis)

    @skfem.BilinearForm
    def mass(u, v, _):
        return density * dot(u, v)

    M = skfem.asm(mass, basis)
    nodes = mesh.p.T
    radius = np.hypot(nodes[:, 0], nodes[:, 1])
    dz = length / (n_axial - 1)

    def nearest_layer(z0):
        return np.abs(nodes[:, 2] - nodes[np.argmin(np.abs(nodes[:, 2] - z0)), 2]) < 1e-3 * dz

    on_bore = np.isclose(radius, bore_radius, rtol=1e-6)
    top = np.isclose(radius, outer_radius, rtol=1e-6) & (nodes[:, 1] > 0.999 * outer_radius)
    sets = {
        "bore_compressor": np.nonzero(on_bore & nearest_layer(shell_z[0]))[0],
        "bore_turbine": np.nonzero(on_bore & nearest_layer(shell_z[1]))[0],
        "clamp": np.nonzero(np.isclose(nodes[:, 2], length))[0],
        "probe_compressor": np.nonzero(top & np.isclose(nodes[:, 2], 0.0))[0][:1],
        "probe_turbine": np.nonzero(top & nearest_layer(shell_z[1] + 2 * dz))[0][:1],
    }
    return fe_model(M, K, nodes, basis.nodal_dofs.T, sets)
