"""``rotorjax.sweep``: whole run-ups over a grid or a list of parameter sets, in memory or
in a folder, on this process or on a Dask cluster.

A sweep's folder (its store) holds ``sweep.json`` (what the sweep is: paths, values,
profile, solver, coupling, t_end, model; a resume must match it), one run-up result file
per member ``members/member_<i>.h5`` (rotorjax.io.results, written segment by segment,
each segment committed atomically), ``members/member_<i>.json`` (the member's summary
entry), and, once every member is done, ``summary.json`` (``{"members": [...]}``) and
``stability.nc`` (the Sub 1/2/3 regimes of every member over rotor speed, netCDF4/HDF5).
:meth:`SweepResult.load` reads a store; :attr:`SweepResult.data` is the members' samples
as one xarray Dataset with a ``member`` axis and the parameter values as coordinates.

A decoupled sweep (``coupling="decoupled"``, ``housing=`` a housing design) may vary
the housing's design fields too (``housing.params.neck_width_x``, ...): the rigid-shell
run-up does not depend on them, so it runs once per distinct set of the other
(rotor, bearing, model) values, into ``runups/runup_<j>.h5``; every member then drives
its own reduced housing with that run-up's shell forces, and its entry (``"runup": j``)
gains the housing's resonance peaks (rotorjax.analysis.sweep_summary.housing_entry).

A coupled sweep with ``housing=`` (a housing design) may vary the same fields: each
member runs coupled with the design at its values, reduced with one number of
fixed-interface modes for the whole sweep (a batch holds one state size): the design's
``n_modes`` where it has one, else the count the base design's reduction keeps below
its cut-off (``sweep.json``'s ``housing.retained_modes``). Each batch (a Dask task)
reduces its members' housings on the host, once per distinct set of housing values,
and its one vmapped build takes them stacked; each entry gains the housing peaks of its
coupled response, labelled by the modes of its own (unreduced) housing.

Members are run in batches (``batch_size``, of run-ups), each batch one vmapped run-up
(rotorjax.dynamics.sweep). With ``client`` (a ``dask.distributed.Client``) each batch is
one task on the cluster: the workers write their members' files into the store (which
must be a folder they all see), the summaries are gathered here. A task whose worker is
lost is run again by Dask on another worker and continues its members' files from
their last committed segments; a killed sweep continues the same way with
``resume=True``.
"""

import itertools
import json
import re
import uuid
from pathlib import Path
from typing import NamedTuple

import equinox as eqx
import numpy as np
import xarray as xr

from rotorjax._version import __version__
from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.recorder import MemoryRecorder
from rotorjax.dynamics.runup import (
    RunUpError,
    _canonical,
    _first_difference,
    check_t_end,
    describe_pytree,
)
from rotorjax.dynamics.solve import SolverSettings
from rotorjax.dynamics.speed import AbstractSpeedProfile, LinearRamp
from rotorjax.io.results import HDF5Recorder, ResultFileError, RunUpResult, read_checkpoint
from rotorjax.model.housing_source import as_housing_source
from rotorjax.model.parameter_paths import check_values, is_housing_path
from rotorjax.reduction.housing import source_mode_count

SPEC_FILE = "sweep.json"
SUMMARY_FILE = "summary.json"
STABILITY_FILE = "stability.nc"
MEMBERS = "members"
RUNUPS = "runups"
_MEMBER_FILE = re.compile(r"^member_\d+\.(h5|json)(\.lock|\.tmp)?$")
_RUNUP_FILE = re.compile(r"^runup_\d+\.h5(\.lock|\.tmp)?$")


def parameter_values(parameters: dict, grid: bool = True):
    """``(paths, values)`` of a parameter dict ``{path: values}``: the product of the value
    lists (``grid``, the first path varying slowest) or their rows taken together (a list
    of points: every list of one length)."""
    if not isinstance(parameters, dict) or not parameters:
        raise ValueError("parameters: give a dict {path: values} with at least one path")
    paths = list(parameters)
    columns = []
    for path in paths:
        column = np.atleast_1d(np.asarray(parameters[path], dtype=float))
        if column.ndim != 1 or column.size == 0:
            raise ValueError(f"{path}: give a non-empty list of values")
        columns.append(column)
    if grid:
        values = np.array(list(itertools.product(*columns)), dtype=float)
    else:
        lengths = {len(c) for c in columns}
        if len(lengths) > 1:
            raise ValueError(f"parameters: a list of points needs one length for every "
                             f"path, got {dict(zip(paths, map(len, columns)))}")
        values = np.stack(columns, axis=1)
    return paths, values.reshape(-1, len(paths))


def member_file(out, i) -> Path:
    return Path(out) / MEMBERS / f"member_{i:05d}.h5"


def runup_file(out, j) -> Path:
    """Run-up ``j`` of a decoupled sweep (shared by the members that differ only in the
    housing)."""
    return Path(out) / RUNUPS / f"runup_{j:05d}.h5"


def check_sweep_parameters(model, paths, values, coupling=Coupling.RIGID, housing=None):
    """Check a sweep's paths and values against ``model`` (and the housing design of a
    decoupled or coupled sweep): ``(values, housing design or None)``. Housing paths
    are refused in rigid sweeps (there is no housing to compute) and in coupled sweeps
    without ``housing=`` (the model holds its housing already reduced)."""
    coupling = Coupling.parse(coupling)
    paths = list(paths)
    values = np.asarray(values, dtype=float).reshape(-1, len(paths))
    housing_paths = [p for p in paths if is_housing_path(p)]
    if housing_paths and coupling is Coupling.RIGID:
        raise ValueError(f"{housing_paths[0]}: a housing design field in a rigid sweep, which "
                         "has no housing to compute; sweep it with coupling='decoupled' (the "
                         "housing driven by the rigid run-up's shell forces) or "
                         "coupling='coupled', with housing=")
    if housing_paths and coupling is Coupling.COUPLED and housing is None:
        raise ValueError(f"{housing_paths[0]}: a housing design field in a coupled sweep "
                         "needs housing= (a HousingSource, HousingFrameParams or Housing: "
                         "what every member's housing is made from; the model holds its "
                         "housing already reduced)")
    design = None
    if coupling is Coupling.DECOUPLED:
        if housing is None:
            raise ValueError("coupling='decoupled': give housing= (a HousingSource, "
                             "HousingFrameParams or Housing: the housing the shell forces "
                             "drive)")
        design = as_housing_source(housing)
    elif coupling is Coupling.COUPLED and housing is not None:
        design = as_housing_source(housing)
    elif housing is not None:
        raise ValueError(f"housing=: only for coupling='decoupled' or 'coupled' (this sweep "
                         f"is {coupling.value})")
    h = [j for j, p in enumerate(paths) if is_housing_path(p)]
    m = [j for j, p in enumerate(paths) if not is_housing_path(p)]
    values = values.copy()
    if m:
        values[:, m] = check_values(model, [paths[j] for j in m], values[:, m])
    if h:
        values[:, h] = check_values(design, [paths[j] for j in h], values[:, h])
    return values, design


def runup_plan(paths, values):
    """``(columns, rows, runup_of)``: the columns of the non-housing paths, their distinct
    rows in order of first appearance (the run-ups) and the run-up of each member."""
    columns = [j for j, p in enumerate(paths) if not is_housing_path(p)]
    index, runup_of = {}, []
    for row in np.asarray(values, dtype=float)[:, columns]:
        runup_of.append(index.setdefault(tuple(row.tolist()), len(index)))
    rows = np.array(list(index), dtype=float).reshape(len(index), len(columns))
    return columns, rows, runup_of


class CoupledHousing(NamedTuple):
    """The housing of a coupled sweep over housing designs: every member's housing is
    ``design`` with its values at ``paths``, reduced with ``n_modes`` fixed-interface
    modes (one count for the whole sweep: a batch holds one state size)."""

    design: object
    paths: list
    n_modes: int


def _spec(model, paths, values, profile, settings, coupling, t_end, design=None,
          retained_modes=None) -> dict:
    housing = None if design is None else {
        "reduction": design.reduction_options(), "mounts": list(design.mount_names),
        **describe_pytree(design)}
    if retained_modes is not None:  # coupled: the one count of every member's reduction
        housing["retained_modes"] = int(retained_modes)
    return {"rotorjax_version": __version__, "paths": list(paths),
            "values": np.asarray(values).tolist(),
            "coupling": Coupling.parse(coupling).value, "t_end": t_end,
            "profile": {"type": type(profile).__name__, **describe_pytree(profile)},
            "solver": settings.as_dict(), "model": describe_pytree(model),
            "housing": housing}


def _check_spec(out, spec):
    path = Path(out) / SPEC_FILE
    if not path.is_file():
        raise RunUpError(f"cannot resume the sweep in {out}: no {SPEC_FILE} there")
    try:
        stored = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise RunUpError(f"cannot resume the sweep in {out}: {path} is unreadable "
                         f"({error})") from None
    for key in ("paths", "values", "coupling", "t_end", "profile", "solver", "model",
                "housing"):
        if _canonical(stored.get(key)) != _canonical(spec[key]):
            raise RunUpError(f"cannot resume the sweep in {out}: its {key} differs from this "
                             f"sweep's ({_first_difference(stored.get(key), spec[key])})")


def _clear_members(out):
    for name in (Path(out) / SUMMARY_FILE, Path(out) / STABILITY_FILE):
        name.unlink(missing_ok=True)
    for folder, pattern in ((Path(out) / MEMBERS, _MEMBER_FILE), (Path(out) / RUNUPS, _RUNUP_FILE)):
        if folder.is_dir():
            for file in folder.iterdir():
                if pattern.match(file.name):
                    file.unlink()


def _member_recorder(path: Path) -> HDF5Recorder:
    """The recorder of one member's file: it resumes what an earlier attempt committed.
    A file with nothing committed, or one that cannot be read (a worker lost while it
    wrote it, e.g. killed in its first write), holds nothing to keep: it starts again."""
    if path.is_file():
        try:
            checkpoint = read_checkpoint(path)
        except (ResultFileError, OSError):
            checkpoint = None
        if checkpoint is None:
            path.unlink()
    return HDF5Recorder(path, resume=path.is_file())


def run_batch(model, paths, values, indices, profile, t_end, settings, coupling, out,
              progress=False, batch_size=None, compile_cache=None, housing=None, pin=False):
    """Run members ``indices`` (rows of ``values``) as one vmapped batch and summarise
    them: ``[(index, summary entry, regimes, result or None), ...]``.

    With ``out``, each member continues its file there if it has one (a rerun of a lost
    batch, a resume) and its entry goes to ``members/member_<i>.json``; the result in
    the list is then None (read it from the file). This is the task a Dask worker runs;
    ``compile_cache``: a folder for JAX's persistent compile cache (a restarted worker
    then reuses the compiled solve).

    ``housing`` (a decoupled sweep): ``(design, housing_paths, jobs)``; ``indices`` and
    ``values`` are then run-ups (``runups/runup_<j>.h5``; ``model`` without its housing,
    ``coupling`` "rigid") and ``jobs[j]`` lists run-up ``j``'s members as ``(member
    index, parameters dict, housing values)``; each member's housing is the design with
    its values, reduced, and driven by the run-up's shell forces.

    ``housing`` (a coupled sweep over housing designs): a :class:`CoupledHousing`;
    ``paths`` then hold its housing paths too, and each member runs coupled with the
    design at its values, reduced with the sweep's one mode count; its entry gains the
    housing peaks of the coupled response (labelled by its own housing's modes).
    """
    import rotorjax  # noqa: F401 -- float64 and the XLA threads, before any JAX work

    if compile_cache is not None:
        from rotorjax._runtime import enable_compilation_cache

        enable_compilation_cache(Path(compile_cache))
    from rotorjax.analysis.sweep_summary import member_summaries
    from rotorjax.dynamics.sweep import simulate_sweep

    indices = list(indices)
    rows = np.asarray(values, dtype=float)[indices]
    coupled = housing if isinstance(housing, CoupledHousing) else None
    if coupled is not None:
        housing = None  # one run-up per member, as without a housing design
    file = member_file if housing is None else runup_file
    if out is None:
        recorders = [MemoryRecorder() for _ in indices]
    else:
        files = [file(out, i) for i in indices]
        files[0].parent.mkdir(parents=True, exist_ok=True)
        member_file(out, 0).parent.mkdir(parents=True, exist_ok=True)
        recorders = [_member_recorder(f) for f in files]
    where = [f"member {i}" if out is None else str(file(out, i)) for i in indices]
    reduced = {}  # housing values -> (housing, reduced housing), once per distinct set
    run_paths, run_rows, coupled_housings = paths, rows, None
    if coupled is not None:  # the members' housings first (the batch's build needs them)
        columns = [j for j, p in enumerate(paths) if is_housing_path(p)]
        others = [j for j, p in enumerate(paths) if not is_housing_path(p)]
        run_paths, run_rows = [paths[j] for j in others], rows[:, others]
        coupled_housings = [_coupled_housing(coupled, row[columns], reduced) for row in rows]
    try:
        outcomes = simulate_sweep(model, run_paths, run_rows, profile, recorders=recorders,
                                  coupling=coupling, settings=settings, t_end=t_end,
                                  progress=progress, batch_size=batch_size, where=where,
                                  housings=None if coupled is None else
                                  [c[1] for c in coupled_housings],
                                  parameters=[dict(zip(paths, row.tolist())) for row in rows],
                                  pin=pin)
    finally:
        for recorder in recorders:
            if out is not None:
                recorder.close()
    done = []
    for k, i in enumerate(indices):
        if out is None:
            result = RunUpResult.from_memory(recorders[k], outcomes[k])
        else:
            result = RunUpResult.load(file(out, i))
        if coupled is not None:
            members = [(i, dict(zip(paths, rows[k].tolist())), None)]
            unreduced, reduced_housing, own = coupled_housings[k]
            entries = member_summaries(result, [members[0][1]], [(unreduced, reduced_housing)],
                                       coupling=Coupling.COUPLED)
            entries[0][0]["housing_retained_modes"] = coupled.n_modes
            entries[0][0]["housing_cutoff_modes"] = own
        elif housing is None:
            members = [(i, dict(zip(paths, rows[k].tolist())), None)]
            entries = member_summaries(result, [members[0][1]])
        else:
            members = housing[2][i]
            entries = member_summaries(result, [m[1] for m in members],
                                       [_member_housing(housing, m[2], reduced)
                                        for m in members])
        for (member, _, _), (entry, regimes) in zip(members, entries):
            if housing is not None:
                entry["runup"] = i
            if out is not None:
                member_file(out, member).with_suffix(".json").write_text(
                    json.dumps(entry, indent=2))
            done.append((member, entry, regimes, result if out is None else None))
    return done


def _member_housing(housing, values, cache):
    """``(housing, reduced housing)`` of the design with ``values`` at the housing paths."""
    from rotorjax.reduction.housing import reduce_housing_source

    design, paths, _ = housing
    key = tuple(np.asarray(values, dtype=float).tolist())
    if key not in cache:
        cache[key] = reduce_housing_source(_variant(design, paths, values))
    return cache[key]


def _variant(design, paths, values):
    from rotorjax.model.parameter_paths import set_parameters

    return set_parameters(design, paths, values) if paths else design


def _coupled_housing(coupled, values, cache):
    """``(housing, reduced housing, own count)`` of a member of a coupled sweep: the design
    with ``values`` at the housing paths, reduced with the sweep's mode count, and the
    count its own reduction (the design's rule at these values) would keep."""
    from rotorjax.reduction.housing import reduce_housing

    key = tuple(np.asarray(values, dtype=float).tolist())
    if key not in cache:
        variant = _variant(coupled.design, coupled.paths, values)
        housing = variant.build()
        cache[key] = (housing, reduce_housing(housing, n_modes=coupled.n_modes),
                      source_mode_count(variant, housing))
    return cache[key]


def _as_numpy(tree):
    """Leaves as numpy arrays: a model shipped to a worker is rebuilt there with float64
    (a JAX array unpickled before rotorjax enabled float64 would become float32)."""
    import jax

    return jax.tree_util.tree_map(lambda a: np.asarray(a) if eqx.is_array(a) else a, tree)


def sweep(
    model,
    parameters: dict,
    profile: AbstractSpeedProfile | None = None,
    *,
    t_end: float | None = None,
    grid: bool = True,
    settings: SolverSettings | None = None,
    coupling: Coupling | str = Coupling.RIGID,
    housing=None,
    out: str | Path | None = None,
    resume: bool = False,
    progress: bool = True,
    batch_size: int | None = None,
    client=None,
    pin: bool = False,
) -> "SweepResult":
    """Run-ups of ``model`` for every parameter set of ``parameters``.

    Args:
        model: a :class:`rotorjax.Turbocharger`.
        parameters: ``{path: values}``; paths as in model files
            (``bearings.inner.clearance`` every bearing, ``bearings[0].inner.clearance``
            one, ``rotor.unbalances[1].mass_radius``, ...; ``rotorjax.parameter_paths``
            lists a model's); in a decoupled sweep, or a coupled one with ``housing=``,
            also the housing's design fields (``housing.params.neck_width_x``, ...;
            ``rotorjax.parameter_paths(design)``).
        grid: every combination of the values (True) or one member per row (False: a
            list of points, e.g. a Latin hypercube; every list of one length).
        profile, t_end, settings: as for :func:`rotorjax.run_up`.
        coupling: ``"rigid"``, ``"coupled"`` (as for :func:`rotorjax.run_up`) or
            ``"decoupled"``: rigid-shell run-ups whose shell forces then drive the
            housing of ``housing``, one run-up per distinct set of the non-housing
            values (module docstring).
        housing: the housing design of a decoupled sweep (a
            :class:`rotorjax.HousingSource`, or a ``HousingFrameParams`` or ``Housing``
            reduced with ``reduce_housing``'s defaults); in a coupled sweep, what every
            member's housing is made from, in place of the model's reduced housing
            (each reduced with the base design's number of modes, module docstring).
        out: the sweep's folder (module docstring); None keeps everything in memory.
        resume: continue the sweep in ``out`` (same parameters, model, profile, solver).
        batch_size: members (run-ups, for a decoupled sweep) per vmapped batch (default:
            all in one).
        client: a ``dask.distributed.Client``: each batch is one task on its cluster
            (needs ``out``, a folder every worker can write).
        pin: in this process on one device, step on one CPU core after each batch's first
            segment (as ``rotorjax.run_up(..., pin=True)``). XLA's threads migrating
            between cores cost about as much per loop iteration as a single run-up's
            step (one run-up: 7.2-7.4 s pinned against 12.3-17.4 s, the preset's first
            2 s), so small batches gain most; a batch of 8 members took the same either
            way. ``rotorjax sweep`` pins unless ``--no-pin`` or on Dask workers
            (``client``: not pinned).

    Returns a :class:`SweepResult`. A member that stops early (contact, ...) keeps its
    status and data; the others go on.
    """
    profile = LinearRamp() if profile is None else profile
    settings = SolverSettings() if settings is None else settings
    t_end = check_t_end(profile.t_end if t_end is None else t_end)
    coupling = Coupling.parse(coupling)
    paths, values = parameter_values(parameters, grid)
    values, design = check_sweep_parameters(model, paths, values, coupling, housing)
    if resume and out is None:
        raise RunUpError("resume=True needs out= (the folder of the sweep to continue)")
    if client is not None and out is None:
        raise ValueError("client=: a distributed sweep needs out= (a folder every worker "
                         "can write)")
    jobs = coupled = None
    runup_paths, runup_values, runup_model = paths, values, model
    if coupling is Coupling.COUPLED and design is not None:
        base = design.build()
        if len(base.bearing_names) != len(model.bearings):
            raise ValueError(f"housing=: its housing has {len(base.bearing_names)} bearing "
                             f"shells {base.bearing_names} for the model's "
                             f"{len(model.bearings)} bearings (one shell per bearing)")
        # every member reduces its housing with the base design's count (one state size)
        coupled = CoupledHousing(design, [p for p in paths if is_housing_path(p)],
                                 source_mode_count(design, base))
        runup_model = eqx.tree_at(lambda m: m.housing, model, None, is_leaf=lambda x: x is None)
    elif design is not None:
        columns, runup_values, runup_of = runup_plan(paths, values)
        runup_paths = [paths[j] for j in columns]
        housing_paths = [p for p in paths if is_housing_path(p)]
        h = [j for j, p in enumerate(paths) if is_housing_path(p)]
        jobs = {j: [] for j in range(len(runup_values))}
        for i, j in enumerate(runup_of):
            jobs[j].append((i, dict(zip(paths, values[i].tolist())), values[i, h]))
        # the rigid-shell run-up: the model without its housing (as `rotorjax run-up
        # --coupling decoupled` runs it)
        runup_model = eqx.tree_at(lambda m: m.housing, model, None, is_leaf=lambda x: x is None)
    runup_coupling = coupling.dynamics
    size = len(runup_values) if batch_size is None else int(batch_size)
    if size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    n = len(runup_values)
    batches = [list(range(a, min(a + size, n))) for a in range(0, n, size)]
    if out is not None:
        out = Path(out)
        spec = (_spec(model, paths, values, profile, settings, coupling, t_end, design)
                if coupled is None else
                _spec(runup_model, paths, values, profile, settings, coupling, t_end, design,
                      coupled.n_modes))
        if resume:
            _check_spec(out, spec)
        else:
            out.mkdir(parents=True, exist_ok=True)
            _clear_members(out)
            (out / SPEC_FILE).write_text(json.dumps(spec, indent=2))

    def housing_of(batch):
        if coupled is not None:
            return coupled
        return None if jobs is None else (design, housing_paths, {j: jobs[j] for j in batch})

    args = (runup_paths, runup_values)
    if client is None:
        done = []
        for batch in batches:
            done += run_batch(runup_model, *args, batch, profile, t_end, settings,
                              runup_coupling, out, progress=progress, batch_size=size,
                              housing=housing_of(batch), pin=pin)
    else:
        done = _run_on_cluster(client, _as_numpy(runup_model), args, batches,
                               _as_numpy(profile), t_end, settings, runup_coupling, out, size,
                               progress, lambda batch: _as_numpy(housing_of(batch)),
                               None if jobs is not None else n)
    done.sort(key=lambda d: d[0])
    result = SweepResult(paths, values, [d[1] for d in done], [d[2] for d in done],
                         [d[3] for d in done] if out is None else None, out)
    if out is not None:
        result.save_summary(out)
    return result


def _run_on_cluster(client, model, args, batches, profile, t_end, settings, coupling, out,
                    size, progress, housing_of, total):
    import jax
    from dask.distributed import as_completed
    from tqdm.auto import tqdm

    cache = jax.config.jax_compilation_cache_dir
    token = uuid.uuid4().hex[:8]
    futures = [client.submit(run_batch, model, *args, batch, profile, t_end, settings,
                             coupling, str(out), False, size, cache, housing_of(batch),
                             key=f"rotorjax-sweep-{token}-batch-{k}", pure=False)
               for k, batch in enumerate(batches)]
    done = []  # total: the members (None for a decoupled sweep's run-up batches)
    with tqdm(total=total, disable=not progress, unit="member",
              desc="sweep (dask)") as bar:
        for future in as_completed(futures):
            part = future.result()
            done += part
            bar.update(len(part))
    return done


class SweepResult:
    """A sweep: its parameters, the per-member summary table and regimes, the members'
    run-ups (in memory, or the files of its folder; in a decoupled sweep, members that
    differ only in the housing share one run-up, their entries' ``runup``)."""

    def __init__(self, paths, values, entries, regimes, results=None, out=None):
        self.paths = list(paths)
        self.values = np.asarray(values, dtype=float).reshape(-1, len(self.paths))
        self.summary = list(entries)
        self.runups = ([e["runup"] for e in self.summary]
                       if self.summary and all("runup" in e for e in self.summary) else None)
        self._regimes = list(regimes)
        self._results = results
        self.out = None if out is None else Path(out)

    def __len__(self):
        return len(self.summary)

    def __repr__(self):
        counts = {s: self.status.count(s) for s in dict.fromkeys(self.status)}
        return f"SweepResult(members={len(self)}, parameters={self.paths}, status={counts})"

    @property
    def status(self) -> list[str]:
        return [entry["status"] for entry in self.summary]

    def member(self, i) -> RunUpResult:
        """Member ``i``'s run-up."""
        if self._results is not None:
            return self._results[i]
        if self.runups is not None:
            return RunUpResult.load(runup_file(self.out, self.runups[i]))
        return RunUpResult.load(member_file(self.out, i))

    def table(self):
        """The summary as a ``pandas.DataFrame``, one row per member: the parameters,
        status, Sub onsets, Sub 2 frequencies and band, eccentricities, steps; in a
        decoupled sweep also its run-up, the largest housing peaks
        (``housing_peak<k>_order``, ``_frequency_hz``, ``_amplitude_C_o``, ``_speed_hz``,
        ``_mode``, ``_mode_frequency_hz``) and the shell deformations per bearing; in a
        coupled sweep over housing designs the same housing columns (no run-up) and
        ``housing_retained_modes``, ``housing_cutoff_modes``."""
        import pandas as pd

        from rotorjax.analysis.sweep_summary import table_row

        return pd.DataFrame([table_row(e) for e in self.summary]).rename_axis("member")

    @property
    def stability(self) -> xr.Dataset:
        """Sub 1/2/3 present (1/0) and the Sub 2 frequency over ``(member, speed_hz)``."""
        from rotorjax.analysis.sweep_summary import stability_dataset

        return stability_dataset(self._regimes, self.paths, self.values)

    @property
    def data(self) -> xr.Dataset:
        """Every member's samples (docs/results.md) with a ``member`` axis first, the
        parameter values as coordinates over it and ``status`` per member; a member that
        stopped early is NaN after its stop."""
        members = [self.member(i).data for i in range(len(self))]
        data = xr.concat(members, dim="member", join="outer", combine_attrs="drop",
                         data_vars="all", coords="minimal", compat="override")
        coords = {p: ("member", self.values[:, j]) for j, p in enumerate(self.paths)}
        data = data.assign_coords(member=np.arange(len(self)), **coords)
        data["status"] = ("member", np.asarray(self.status, dtype=str))
        data.attrs["parameters"] = json.dumps(self.paths)
        return data

    def save_summary(self, out):
        """``summary.json`` and ``stability.nc`` into the folder ``out``."""
        out = Path(out)
        (out / SUMMARY_FILE).write_text(json.dumps({"parameters": self.paths,
                                                    "members": self.summary}, indent=2))
        self.stability.to_netcdf(out / STABILITY_FILE, engine="h5netcdf")

    @classmethod
    def load(cls, out) -> "SweepResult":
        """A finished sweep's folder (``summary.json`` and ``stability.nc``)."""
        from rotorjax.analysis.regimes import REGIMES
        from rotorjax.analysis.sweep_summary import SUB2_FREQ

        out = Path(out)
        summary = json.loads((out / SUMMARY_FILE).read_text())
        paths = summary["parameters"]
        entries = summary["members"]
        values = [[e["parameters"][p] for p in paths] for e in entries]
        with xr.open_dataset(out / STABILITY_FILE, engine="h5netcdf") as stability:
            stability = stability.load()
        regimes = []
        for i in range(len(entries)):
            row = stability.isel(member=i)
            reached = np.isfinite(row[REGIMES[0].value].values)
            regimes.append({"speed_hz": stability["speed_hz"].values[reached],
                            **{n: row[n].values[reached]
                               for n in (*(r.value for r in REGIMES), SUB2_FREQ)}}
                           if reached.any() else None)
        return cls(paths, values, entries, regimes, None, out)
