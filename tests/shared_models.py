"""Small models shared by several test modules (one structure each, so that compiled
solves are reused across modules in a worker): a 0.2 kg turbocharger on two floating
ring bearings, the run-up settings of its tests, and a clamped-tube housing."""

import functools

import jax
import jax.numpy as jnp
import numpy as np

import rotorjax as rj
from rotorjax.dynamics import runup as runup_module
from rotorjax.dynamics.solve import SolverSettings
from rotorjax.model.beam_frame import BeamFrame, circular_tube, frame_dof_names, frame_matrices
from rotorjax.model.housing import Housing
from rotorjax.model.turbocharger import Turbocharger

SETTINGS = SolverSettings(segment_duration=0.02, sample_rate_hz=500.0)
GRAVITY = 9.81


def small_turbocharger(gravity=GRAVITY, unbalance=0.0, wheel_masses=(0.035, 0.095)):
    """A 0.2 kg rotor on two floating ring bearings (docs/physics.md starting set), 8 elements."""
    z = np.array([0.0, 15.0, 32.5, 50.0, 65.0, 80.0, 95.0, 110.0, 130.0]) * 1e-3
    steel = rj.Material(E=211e9, G=81.2e9, rho=7810.0)
    shaft = rj.Shaft(nodes=z, outer_diameters=np.full(8, 8e-3), material=steel)
    rotor = rj.Rotor(
        shaft=shaft,
        disks=[rj.Disk(node=1, mass=wheel_masses[0], Ip=5.7e-6, Id=3.5e-6),
               rj.Disk(node=7, mass=wheel_masses[1], Ip=1.2e-5, Id=7.0e-6)],
        unbalances=[rj.Unbalance(node=1, mass_radius=unbalance),
                    rj.Unbalance(node=7, mass_radius=unbalance)],
    )
    inner = rj.Film(radius=3.5e-3, length=4.5e-3, clearance=12e-6, viscosity=6e-3)
    outer = rj.Film(radius=5.75e-3, length=5.5e-3, clearance=29e-6, viscosity=10e-3)
    bearings = tuple(rj.FloatingRingBearing(node=n, inner=inner, outer=outer, ring_mass=2.5e-3,
                                            ring_inertia=5.7e-8) for n in (3, 5))
    return Turbocharger(rotor=rotor, bearings=bearings, probe_nodes=(0,),
                        probe_names=("compressor_nose",), n_modes=4, gravity=gravity)


def interrupt_at_second_segment(monkeypatch, module=runup_module, name="solve_window"):
    """Make the second segment solve raise KeyboardInterrupt (Ctrl-C): by default the
    run-up driver's; a sweep's with ``module=rotorjax.dynamics.sweep``,
    ``name="_batched_segment"``. Returns the original solve."""
    calls = {"n": 0}
    original = getattr(module, name)

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, interrupted)
    return original


def record_affinity(monkeypatch, module=runup_module, name="solve_window"):
    """Wrap a segment solve (by default the run-up driver's) so that each call appends
    the CPU cores the process may use to the returned list."""
    import os

    seen = []
    original = getattr(module, name)

    def recording(*args, **kwargs):
        seen.append(os.sched_getaffinity(0))
        return original(*args, **kwargs)

    monkeypatch.setattr(module, name, recording)
    return seen


N_EL = 12


@functools.cache
def tube_matrices():
    """A clamped steel tube along z (0.3 m), 6 DOF per node, node 0 removed."""
    nodes = jnp.stack([jnp.zeros(N_EL + 1), jnp.zeros(N_EL + 1), jnp.linspace(0, 0.3, N_EL + 1)], 1)
    frame = BeamFrame(
        nodes=nodes,
        orientation=jnp.tile(jnp.array([1.0, 0.0, 0.0]), (N_EL, 1)),
        section=jax.tree.map(lambda a: jnp.full(N_EL, a), circular_tube(0.03, 0.004)),
        youngs=jnp.full(N_EL, 210e9),
        shear=jnp.full(N_EL, 80e9),
        density=jnp.full(N_EL, 7800.0),
        point_mass=jnp.array([0.8]),
        point_inertia=jnp.array([[1e-3, 2e-3, 1e-3]]),
        elements=tuple((i, i + 1) for i in range(N_EL)),
        mass_nodes=(N_EL,),
    )
    M, K = frame_matrices(frame)
    return np.asarray(M)[6:, 6:], np.asarray(K)[6:, 6:], frame_dof_names(N_EL + 1)[6:]


def dof(node, k):
    return 6 * (node - 1) + k


def make_housing(M=None, K=None, **kw):
    M0, K0, names = tube_matrices()
    args = dict(
        dof_names=names,
        shell_dofs=((dof(4, 0), dof(4, 1)), (dof(8, 0), dof(8, 1))),
        probe_names=("tip",),
        probe_dofs=((dof(N_EL, 0), dof(N_EL, 1), dof(N_EL, 2)),),
    )
    args.update(kw)
    return Housing(M0 if M is None else M, K0 if K is None else K, **args)
