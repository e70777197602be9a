"""How the rotor's bearing shells meet the housing in a run-up: one type for every layer.

- :attr:`Coupling.RIGID`: rigid bearing shells, no housing in the ODE.
- :attr:`Coupling.DECOUPLED`: the rigid-shell run-up first; the film forces it records
  on the shells then drive the housing (rotorjax.analysis.housing_summary, the
  housing response computed afterwards). Its ODE is the rigid one.
- :attr:`Coupling.COUPLED`: rotor and housing in one ODE (the housing modes are states
  and the outer films act between ring and shell).

:attr:`Coupling.dynamics` is the coupling the ODE is built with (RIGID for RIGID and
DECOUPLED), and what a result file records: ``"rigid"`` or ``"coupled"``. A Coupling
is a ``str`` equal to its value, and :meth:`Coupling.parse` reads the plain names, so
every function that takes a coupling takes either.
"""

import enum


class Coupling(enum.StrEnum):
    """``rigid``, ``decoupled`` or ``coupled`` (module docstring)."""

    RIGID = "rigid"
    DECOUPLED = "decoupled"
    COUPLED = "coupled"

    @property
    def dynamics(self) -> "Coupling":
        """The coupling of the run-up's ODE: COUPLED for COUPLED, RIGID otherwise (a
        decoupled run-up integrates the rigid-shell dynamics)."""
        return Coupling.COUPLED if self is Coupling.COUPLED else Coupling.RIGID

    @property
    def uses_housing(self) -> bool:
        """Whether the run-up's analysis needs the model's housing (DECOUPLED, COUPLED)."""
        return self is not Coupling.RIGID

    @classmethod
    def parse(cls, name, where: str = "coupling") -> "Coupling":
        """``name`` (a Coupling or its name, in any case) as a Coupling; anything else
        raises a ValueError that starts with ``where`` and lists the valid names."""
        if isinstance(name, cls):
            return name
        if isinstance(name, str):
            for coupling in cls:
                if name.strip().lower() == coupling.value:
                    return coupling
        raise ValueError(f"{where}: choose from {', '.join(c.value for c in cls)}, "
                         f"got {name!r}")
