"""The subsynchronous whirl regimes of a floating-ring-bearing run-up, as one type.

:class:`Regime` names Sub 1, Sub 2 and Sub 3 (rotorjax.analysis.subsync: Sub 1
conical / inner film, Sub 2 cylindrical / inner film, Sub 3 conical / outer film). Its
value is the key used in files and JSON (``"sub1"``, ``"sub2"``, ``"sub3"``: the
variables of a sweep's ``stability.nc``, the ``sub1_onset_hz`` family of summary.json,
a Hopf point's ``regime``); :attr:`Regime.label` is the name shown to people and used
as a line name in figures and resonance tables (``"Sub 1"``, ...). A ``Regime`` is a
``str`` equal to its value, so code and files that compare with ``"sub2"`` keep
working; :meth:`Regime.parse` reads either spelling.
"""

import enum
import re

_SPELLING = re.compile(r"sub[\s_-]*([123])")


class Regime(enum.StrEnum):
    """Sub 1 / Sub 2 / Sub 3, in this order (the rows of a SubsyncResult's arrays)."""

    SUB1 = "sub1"
    SUB2 = "sub2"
    SUB3 = "sub3"

    @property
    def code(self) -> int:
        """1, 2 or 3: the regime code of a classification (0 there is no regime)."""
        return int(self.value[-1])

    @property
    def row(self) -> int:
        """The row of this regime in arrays of all three (``code - 1``)."""
        return self.code - 1

    @property
    def label(self) -> str:
        """The display name: ``"Sub 1"``, ``"Sub 2"`` or ``"Sub 3"``."""
        return f"Sub {self.code}"

    @classmethod
    def from_code(cls, code: int) -> "Regime":
        """The regime of classification code 1, 2 or 3."""
        if code not in (1, 2, 3):
            raise ValueError(f"regime code: expected 1, 2 or 3, got {code!r}")
        return tuple(cls)[int(code) - 1]

    @classmethod
    def parse(cls, name, where: str = "regime") -> "Regime":
        """``name`` as a Regime: a Regime, a key (``"sub2"``) or a label (``"Sub 2"``),
        in any case, with or without a space, ``_`` or ``-`` before the digit. Anything
        else raises a ValueError that starts with ``where`` and lists the valid names."""
        if isinstance(name, cls):
            return name
        if isinstance(name, str):
            found = _SPELLING.fullmatch(name.strip().lower())
            if found:
                return tuple(cls)[int(found.group(1)) - 1]
        raise ValueError(f"{where}: unknown regime {name!r}; choose from "
                         f"{', '.join(r.value for r in cls)} (or "
                         f"{', '.join(r.label for r in cls)})")


REGIMES: tuple[Regime, ...] = tuple(Regime)
"""All three, in order: Sub 1, Sub 2, Sub 3."""


def parse_regimes(names, where: str = "regimes") -> tuple[Regime, ...]:
    """One regime or several (any iterable of names) as a tuple of Regimes."""
    if isinstance(names, str):
        return (Regime.parse(names, where),)
    try:
        items = tuple(names)
    except TypeError:
        raise ValueError(f"{where}: expected regime names, got {names!r}") from None
    return tuple(Regime.parse(n, where) for n in items)
