"""The state vector of a run-up: named slices and scaling to order one.

Layout (all scaled, see below)::

    [ z_rotor (n_r) | v_rotor (n_r) | z_ring (n_b*2) | v_ring (n_b*2) | w_ring (n_b)
      | z_housing (n_h) | v_housing (n_h) ]

Positions are divided by ``length_scale`` (the smallest film clearance) and by a
per-coordinate factor that makes each reduced rotor coordinate move the rotor by
about one length scale; velocities are divided further by the reference spin speed
``omega_ref``, ring spins by ``omega_ref``. With every state of order one, one
absolute tolerance fits all of them (docs/numerics.md, "State scaling").
"""

import equinox as eqx


class StateLayout(eqx.Module):
    """Sizes of the subsystems and the slices of each state block."""

    n_rotor: int = eqx.field(static=True)
    n_bearings: int = eqx.field(static=True)
    n_housing: int = eqx.field(static=True, default=0)

    @property
    def sizes(self) -> dict[str, int]:
        return {
            "z_rotor": self.n_rotor,
            "v_rotor": self.n_rotor,
            "z_ring": 2 * self.n_bearings,
            "v_ring": 2 * self.n_bearings,
            "w_ring": self.n_bearings,
            "z_housing": self.n_housing,
            "v_housing": self.n_housing,
        }

    @property
    def size(self) -> int:
        return sum(self.sizes.values())

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in self.sizes.items():
            out[name] = slice(start, start + n)
            start += n
        return out

    def split(self, x):
        """The state blocks of ``x`` as a dict of arrays (ring blocks as (n_b, 2))."""
        blocks = {name: x[s] for name, s in self.slices().items()}
        blocks["z_ring"] = blocks["z_ring"].reshape(self.n_bearings, 2)
        blocks["v_ring"] = blocks["v_ring"].reshape(self.n_bearings, 2)
        return blocks

    def kinematic_pairs(self):
        """``(z_index, v_index)``: each position state and the velocity state whose scaled
        value is its rate (dz/dt = omega_ref v for the rotor, ring and housing blocks)."""
        sl = self.slices()
        pairs = [("z_rotor", "v_rotor"), ("z_ring", "v_ring"), ("z_housing", "v_housing")]
        z = [i for a, _ in pairs for i in range(sl[a].start, sl[a].stop)]
        v = [i for _, b in pairs for i in range(sl[b].start, sl[b].stop)]
        return tuple(z), tuple(v)
