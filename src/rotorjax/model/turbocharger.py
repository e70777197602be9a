"""The turbocharger model: a rotor in two floating ring bearings, with probes.

It says what the machine is; ``rotorjax.dynamics.system.build_system`` turns it
into the run-up ODE (Craig-Bampton reduction of the shaft with the journal nodes'
x, y as interface, ``n_modes`` fixed-interface modes).
"""

import equinox as eqx

from rotorjax.model.validation import require_nonnegative

GRAVITY = 9.81  # m/s^2, along -y: the default of every model, preset and model file


class Turbocharger(eqx.Module):
    """Rotor + floating ring bearings + gravity + named probe points (+ optional housing).

    Any number of bearings (one for a Jeffcott rotor whose single bearing stands for
    two, see examples/jeffcott_floating_ring.py).

    Args:
        rotor: a :class:`rotorjax.Rotor` (shaft, wheels, unbalances), or a rotor given by
            its matrices (:meth:`rotorjax.Rotor.from_matrices`, any DOFs per node); the
            bearing and probe nodes need DOFs named ``x{node}`` and ``y{node}``.
        bearings: the :class:`rotorjax.FloatingRingBearing` s, compressor side first.
        bearing_names: a name per bearing (default ``("compressor", "turbine")``).
        probe_nodes / probe_names: shaft nodes whose x, y are recorded.
        n_modes: fixed-interface modes kept in the rotor reduction (at most the number
            of DOFs that are not x, y of a bearing node; all of them keep it exact).
        gravity: [m/s^2], acting along -y.
        housing: a reduced housing for ``coupling="coupled"`` (M, K, C, shell_map).
    """

    rotor: eqx.Module
    bearings: tuple
    probe_nodes: tuple[int, ...] = eqx.field(static=True)
    probe_names: tuple[str, ...] = eqx.field(static=True)
    bearing_names: tuple[str, ...] = eqx.field(static=True, default=("compressor", "turbine"))
    n_modes: int = eqx.field(static=True, default=8)
    gravity: float = GRAVITY
    housing: eqx.Module | None = None

    def __check_init__(self):
        if len(self.bearings) != len(self.bearing_names):
            raise ValueError("Turbocharger.bearing_names needs one name per bearing")
        if len(self.probe_nodes) != len(self.probe_names):
            raise ValueError("Turbocharger.probe_names needs one name per probe node")
        names = set(self.rotor.dof_names)
        for field, nodes in (("bearings", [b.node for b in self.bearings]),
                             ("probe_nodes", self.probe_nodes)):
            for k, node in enumerate(nodes):
                missing = [f"{a}{node}" for a in ("x", "y") if f"{a}{node}" not in names]
                if missing:
                    what = f"bearings[{k}].node" if field == "bearings" else f"probe_nodes[{k}]"
                    raise ValueError(f"Turbocharger.{what} = {node}: node not in the rotor "
                                     f"(it has no DOFs named {missing})")
        if not callable(getattr(self.rotor, "unbalance_force", None)):
            raise ValueError("Turbocharger.rotor: needs an unbalance_force method (a "
                             "rotorjax.Rotor, or rotorjax.Rotor.from_matrices for matrices)")
        n_interior = len(self.rotor.dof_names) - 2 * len({b.node for b in self.bearings})
        if not 0 <= self.n_modes <= n_interior:
            raise ValueError(f"Turbocharger.n_modes must be in [0, {n_interior}] (the rotor "
                             f"DOFs that are not x, y of a bearing node), got {self.n_modes}")
        require_nonnegative("Turbocharger.gravity", self.gravity)
