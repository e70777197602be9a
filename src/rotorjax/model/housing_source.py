"""What a housing is made from: its design fields, before the reduction.

A model holds its housing already reduced (``Turbocharger.housing``, a
``ReducedHousing``); a design study varies what the reduction is made from. A
:class:`HousingSource` is that: either the design parameters of the built-in beam-frame
housing (``params``, :class:`rotorjax.HousingFrameParams`, the model file's
``[housing] params``), or a housing given as it is (``housing``, e.g. one imported from
FE matrices) whose float fields are its damping ratio and the stiffnesses of its
elastic mounts (named ``mount_names``, three springs x, y, z each, in the order of
``Housing.mount_dofs``); plus the options of its Craig-Bampton reduction (the model
file's ``cutoff_hz``, ``max_modes``, ``n_modes``; None: ``reduce_housing``'s defaults).

Its float leaves are the housing paths of rotorjax.model.parameter_paths
(``housing.params.neck_width_x``, ``housing.damping_ratio``,
``housing.mounts.inlet.stiffness``); :meth:`HousingSource.build` is the unreduced
:class:`rotorjax.Housing`, and ``rotorjax.reduce_housing_source`` its reduction.
"""

import equinox as eqx
import numpy as np

from rotorjax.model.housing import Housing
from rotorjax.model.housing_frame import HousingFrameParams, build_housing_frame


class HousingSource(eqx.Module):
    """A housing's design fields and its reduction options (module docstring)."""

    params: HousingFrameParams | None
    housing: Housing | None
    mount_names: tuple[str, ...] = eqx.field(static=True)
    cutoff_hz: float | None = eqx.field(static=True)
    max_modes: int | None = eqx.field(static=True)
    n_modes: int | None = eqx.field(static=True)

    def __init__(self, params=None, housing=None, *, mount_names=(), cutoff_hz=None,
                 max_modes=None, n_modes=None):
        self.params = params
        self.housing = housing
        self.mount_names = tuple(str(n) for n in mount_names)
        self.cutoff_hz = None if cutoff_hz is None else float(cutoff_hz)
        self.max_modes = None if max_modes is None else int(max_modes)
        self.n_modes = None if n_modes is None else int(n_modes)

    def __check_init__(self):
        if (self.params is None) == (self.housing is None):
            raise ValueError("HousingSource: give exactly one of params (a HousingFrameParams) "
                             "or housing (a Housing)")
        if self.params is not None and not isinstance(self.params, HousingFrameParams):
            raise ValueError(f"HousingSource.params: a HousingFrameParams, got "
                             f"{type(self.params).__name__}")
        if self.housing is not None and not isinstance(self.housing, Housing):
            raise ValueError(f"HousingSource.housing: a Housing, got "
                             f"{type(self.housing).__name__}")
        if self.params is not None and self.mount_names:
            raise ValueError("HousingSource.mount_names: only for a housing given as it is "
                             "(the frame's mounts are params.mount_stiffness)")
        if self.housing is not None and self.mount_names:
            n = int(np.size(self.housing.mount_stiffness))
            if 3 * len(self.mount_names) != n:
                raise ValueError(f"HousingSource.mount_names: {len(self.mount_names)} names "
                                 f"for {n} mount springs (three per mount)")

    def build(self) -> Housing:
        """The unreduced housing of this design."""
        if self.params is not None:
            return build_housing_frame(self.params)
        return self.housing

    def reduction_options(self) -> dict:
        """The keyword arguments of ``reduce_housing`` that are set (the others default)."""
        options = {"cutoff_hz": self.cutoff_hz, "max_modes": self.max_modes,
                   "n_modes": self.n_modes}
        return {k: v for k, v in options.items() if v is not None}


def as_housing_source(housing) -> HousingSource:
    """A :class:`HousingSource` of a design, frame parameters or a :class:`Housing`."""
    if isinstance(housing, HousingSource):
        return housing
    if isinstance(housing, HousingFrameParams):
        return HousingSource(params=housing)
    if isinstance(housing, Housing):
        return HousingSource(housing=housing)
    raise ValueError(f"housing: a HousingSource, HousingFrameParams or Housing, got "
                     f"{type(housing).__name__}")
