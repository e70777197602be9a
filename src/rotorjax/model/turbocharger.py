"""The turbocharger model: a rotor in two floating ring bearings, with probes.

It says what the machine is; ``rotorjax.dynamics.system.build_system`` turns it
into the run-up ODE (Craig-Bampton reduction of the shaft with the journal nodes'
x, y as interface, ``n_modes`` fixed-interface modes).
"""

import equinox as eqx

from rotorjax.model.validation import require_nonnegative


class Turbocharger(eqx.Module):
    """Rotor + floating ring bearings + gravity + named probe points (+ optional housing).

    Args:
        rotor: a :class:`rotorjax.Rotor` (shaft, wheels, unbalances).
        bearings: the :class:`rotorjax.FloatingRingBearing` s, compressor side first.
        bearing_names: a name per bearing (default ``("compressor", "turbine")``).
        probe_nodes / probe_names: shaft nodes whose x, y are recorded.
        n_modes: fixed-interface modes kept in the rotor reduction.
        gravity: [m/s^2], acting along -y.
        housing: a reduced housing for ``coupling="coupled"`` (M, K, C, shell_map).
    """

    rotor: eqx.Module
    bearings: tuple
    probe_nodes: tuple[int, ...] = eqx.field(static=True)
    probe_names: tuple[str, ...] = eqx.field(static=True)
    bearing_names: tuple[str, ...] = eqx.field(static=True, default=("compressor", "turbine"))
    n_modes: int = eqx.field(static=True, default=8)
    gravity: float = 9.81
    housing: eqx.Module | None = None

    def __check_init__(self):
        if len(self.bearings) != len(self.bearing_names):
            raise ValueError("Turbocharger.bearing_names needs one name per bearing")
        if len(self.probe_nodes) != len(self.probe_names):
            raise ValueError("Turbocharger.probe_names needs one name per probe node")
        n_nodes = len(self.rotor.dof_names) // 4
        for field, nodes in (("bearings", [b.node for b in self.bearings]),
                             ("probe_nodes", self.probe_nodes)):
            bad = [n for n in nodes if not 0 <= n < n_nodes]
            if bad:
                raise ValueError(f"Turbocharger.{field}: node(s) {bad} not in the rotor "
                                 f"(nodes 0..{n_nodes - 1})")
        if self.n_modes < 0:
            raise ValueError("Turbocharger.n_modes must be >= 0")
        require_nonnegative("Turbocharger.gravity", self.gravity)
