"""The sweep driver: whole segmented run-ups of a batch of parameter sets at once.

``simulate_sweep(model, paths, values, ...)`` runs the run-up of
:func:`rotorjax.dynamics.runup.simulate` for every row of ``values`` (the parameters at
``paths``, rotorjax.model.parameter_paths) as one batch: the members' systems are built
by one ``vmap`` of ``build_system`` over the varied leaves (the reduced bases are
canonical, so every member has the same structure), and each segment is one compiled
call of the window solve for all members: on a CPU device the members one after the
other, each member's step loop one compiled kernel, on a GPU side by side in a ``vmap``
(:func:`over_members`). The batch is sharded over ``jax.devices()`` where there are
several. A coupled batch may give every member its
own reduced housing (``housings=``, one per member, all with one number of modes: the
members' states must have one size); the build then maps over them too.

Each member stops on its own: a member that stops (contact, maximum steps, ...) keeps
its status and its data, and its slot in the batch is filled with a copy of a running
member from then on (so it neither costs steps of its own nor holds the batch), while
the others go on. Each member has its own recorder (rotorjax.dynamics.recorder): a
member's segment is committed as a single run-up's is, so a killed sweep continues
from every member's last committed segment (members ahead of the others wait).
"""

import contextlib
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from rotorjax._runtime import loops_compiled, one_core
from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.recorder import CONTINUABLE, STOPPED, Checkpoint, MemoryRecorder
from rotorjax.dynamics.runup import (
    RunOutcome,
    RunUpError,
    RunUpInterrupted,
    _canonical,
    _check_state_basis,
    _first_difference,
    _stop_message,
    check_t_end,
    finish_segment,
    run_meta,
    sample_grid,
)
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import AbstractSpeedProfile, LinearRamp
from rotorjax.dynamics.system import build_system, with_product_patterns
from rotorjax.model.parameter_paths import check_values, set_parameters


@eqx.filter_jit
def _initial(systems, profile):
    """Initial states and the channels there of every member (one compiled call)."""
    y0 = eqx.filter_vmap(lambda s: s.initial_state())(systems)
    return y0, eqx.filter_vmap(lambda s, y: s.channels(0.0, y, profile))(systems, y0)


def batched_systems(model, paths, values, coupling: Coupling | str = Coupling.RIGID,
                    housings=None):
    """The run-up systems of all members: one pytree whose arrays have the member axis
    first (``vmap`` of ``build_system`` over the values at ``paths``; compiled).

    ``housings`` (coupled): the members' reduced housings stacked on a member axis
    (:func:`stack_housings`); member ``i`` runs with housing ``i`` in place of the
    model's."""
    systems = _build_batch(model, tuple(paths), jnp.asarray(values, dtype=float),
                           Coupling.parse(coupling).dynamics, housings)
    return with_product_patterns(systems)  # the members' union, as one build finds them


@eqx.filter_jit
def _build_batch(model, paths, values, coupling, housings):
    def build(v, housing):
        member = set_parameters(model, paths, v) if paths else model
        if housing is not None:
            member = _with_housing(member, housing)
        return build_system(member, coupling)

    return eqx.filter_vmap(build)(values, housings)


def _with_housing(model, housing):
    """``model`` with ``housing`` (a ReducedHousing) as its reduced housing."""
    return eqx.tree_at(lambda m: m.housing, model, housing, is_leaf=lambda x: x is None)


def stack_housings(housings, where=None):
    """The reduced housings of the members (one ReducedHousing each) as one pytree with
    a member axis first. Every member's must have one layout: the same state size, i.e.
    the same number of retained modes (a batch cannot hold two state sizes)."""
    housings = list(housings)
    where = [f"member {i}" for i in range(len(housings))] if where is None else list(where)
    sizes = [int(h.n_dof) for h in housings]
    if len(set(sizes)) > 1:
        k = next(i for i, n in enumerate(sizes) if n != sizes[0])
        raise ValueError(f"coupled sweep: every member's reduced housing needs one size, "
                         f"got {sizes[0]} coordinates in {where[0]} and {sizes[k]} in "
                         f"{where[k]} (reduce them with one n_modes)")
    return jax.tree_util.tree_map(
        lambda *xs: jnp.stack(xs) if eqx.is_array(xs[0]) else xs[0], *housings)


def take(tree, index):
    """Member(s) ``index`` of a batched pytree (its array leaves indexed on axis 0)."""
    return jax.tree_util.tree_map(lambda a: a[index] if eqx.is_array(a) else a, tree)


@eqx.filter_jit
def _batched_segment(shared, batched, profile, y0, live, t0, t1, ts, settings, devices):
    """One segment of every member: ``shared`` and ``batched`` systems (:func:`split_shared`),
    the members' start states ``y0``; each device solves its own share. A slot with
    ``live`` false only fills the batch: its result is not used."""
    def member(system, y):
        sol = solve_window(eqx.combine(shared, system), profile, y, t0, t1, ts, settings)
        # the recorders take the channels: the states at every sample would only be
        # copied to the host and dropped (the end state is in y_end)
        return eqx.tree_at(lambda s: s.states, sol, None)

    def members(shared, batched):
        return over_members(member, devices)(*batched)

    return map_over_devices(members, devices)(shared, (batched, y0, live))


def members_in_turn(devices) -> bool:
    """Whether a device solves its members one after the other (``lax.map``) rather than
    side by side (``vmap``): on CPU devices whose loops XLA compiles as one kernel
    (rotorjax._runtime.configure_xla_loops).

    Why: a ``vmap`` of the adaptive solve steps every member in lockstep and writes each
    member's samples at its own index, a scatter, which keeps the loop out of one kernel;
    one member's loop is a kernel. Measured on one core (benchmarks/sweep.py, 0.02 s
    windows of the preset): 32 members in turn 18.7 ms per member, in a ``vmap``
    20.8 ms (and a lone member 21 ms; docs/sweeps.md, "Throughput").
    """
    return loops_compiled() and all(d.platform == "cpu" for d in devices)


def over_members(member, devices):
    """``member(*args, live)`` for every member of ``args`` (pytrees with the member axis
    first; ``live``: a bool per member, false for slots that only fill a batch): in turn
    on CPU devices (:func:`members_in_turn`, a slot that is not live costs nothing),
    else vmapped (where every slot steps with the others)."""
    if not members_in_turn(devices):
        return lambda *args: eqx.filter_vmap(member)(*args[:-1])

    def in_turn(*args):
        def one(arrays):
            *inputs, live = eqx.combine(arrays, static)
            shapes = jax.eval_shape(member, *inputs)

            def skip(*_):
                return jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)

            return jax.lax.cond(live, member, skip, *inputs)

        arrays, static = eqx.partition(args, eqx.is_array)
        return jax.lax.map(one, arrays)

    return in_turn


def split_shared(systems):
    """``(shared, batched)``: the batched ``systems`` (member axis first) split into the
    leaves that are equal for every member, taken once (``shared``), and the others
    (``batched``), two complementary pytrees (``eqx.combine`` joins them). Decided on the
    host, once per sweep.

    A sweep over a film viscosity changes only the film coefficients; every matrix of
    the system is the same for all members. Kept unbatched, a product of such a matrix
    with the members' states is one matrix-matrix product instead of one matrix-vector
    product per member (measured: 20 % less time per member at 32 members,
    docs/sweeps.md).
    """
    def varies(leaf):
        if not eqx.is_array(leaf):
            return False
        host = np.asarray(leaf)
        # one member: nothing to share (and the batch keeps a member axis to map over)
        return host.shape[0] == 1 or not np.array_equal(
            host, np.broadcast_to(host[:1], host.shape))

    batched, rest = eqx.partition(systems, jax.tree_util.tree_map(varies, systems))
    shared = jax.tree_util.tree_map(lambda a: a[0] if eqx.is_array(a) else a, rest)
    return shared, batched


def map_over_devices(fn, devices):
    """``fn(shared, batched)`` (``batched``: pytrees whose arrays all have the member axis
    first; it returns such pytrees: the members' solves, :func:`over_members`) run on each of
    ``devices`` for its own share of the members, each share independently
    (``jax.shard_map``), with ``shared`` (anything else) on every device.

    Why not ``jit`` with sharded inputs: the partitioner then compiles one program for all
    devices, and a vmapped adaptive solve's loop (it runs while any member still steps)
    needs every device's members at every step, so the devices synchronise once per
    step, which on host devices cost more than the second core gained (measured:
    docs/sweeps.md). Under ``shard_map`` each device loops over its own members until they
    are done. The member count must be a multiple of the devices'.
    """
    from jax.sharding import Mesh, PartitionSpec

    devices = list(devices)
    if len(devices) == 1:
        return fn
    mesh = Mesh(np.array(devices), ("member",))

    def mapped(shared, batched):
        shared_arrays, shared_static = eqx.partition(shared, eqx.is_array)
        batched_arrays, batched_static = eqx.partition(batched, eqx.is_array)

        def local(shared_arrays, batched_arrays):
            out = fn(eqx.combine(shared_arrays, shared_static),
                     eqx.combine(batched_arrays, batched_static))
            return eqx.filter(out, eqx.is_array)

        return jax.shard_map(local, mesh=mesh,
                             in_specs=(PartitionSpec(), PartitionSpec("member")),
                             out_specs=PartitionSpec("member"),
                             check_vma=False)(shared_arrays, batched_arrays)

    return mapped


class _Member:
    """Where one member stands: its last committed segment and state, steps, status."""

    def __init__(self, meta, recorder):
        self.meta, self.recorder = meta, recorder
        self.segment, self.state = -1, None
        self.stats = {"num_steps": 0, "num_rejected": 0}
        self.status, self.message, self.done = "running", "", False

    def checkpoint(self):
        return Checkpoint(self.segment, self.state, **self.stats)


def _stored_member(member, stored, where):
    """Take over a recorder's stored run: a finished or stopped one stays as it is, a
    running or interrupted one continues; another run's is refused. False: the run was
    killed before its first commit (it starts from the initial state)."""
    for key in ("model", "profile", "solver", "coupling", "t_end"):
        mine, theirs = member.meta.attrs[key], stored.attrs.get(key)
        if _canonical(mine) != _canonical(theirs):
            raise RunUpError(f"cannot resume {where}: its {key} differs from this sweep "
                             f"member's ({_first_difference(theirs, mine)})")
    if stored.status not in (*CONTINUABLE, *STOPPED, "ok"):
        raise RunUpError(f"cannot resume {where}: unknown status {stored.status!r}")
    if stored.checkpoint is None:
        if stored.status in CONTINUABLE:  # killed before its first commit: start afresh
            return False
        raise RunUpError(f"cannot resume {where}: it holds no committed segment")
    _check_state_basis(stored.attrs.get("state_basis"), member.meta.attrs["state_basis"], where)
    cp = stored.checkpoint
    member.segment, member.state = cp.segment, np.asarray(cp.state)
    member.stats = {"num_steps": cp.num_steps, "num_rejected": cp.num_rejected}
    if stored.status not in CONTINUABLE:
        member.status, member.message, member.done = stored.status, stored.message, True
    return True


def simulate_sweep(
    model,
    paths,
    values,
    profile: AbstractSpeedProfile | None = None,
    *,
    recorders=None,
    coupling: Coupling | str = Coupling.RIGID,
    settings: SolverSettings | None = None,
    t_end: float | None = None,
    progress: bool = True,
    where=None,
    batch_size: int | None = None,
    devices=None,
    housings=None,
    parameters=None,
    pin: bool = False,
) -> list[RunOutcome]:
    """Run-ups of ``model`` with ``values[i]`` at ``paths`` for every member ``i``.

    Args:
        model: a :class:`rotorjax.Turbocharger`.
        paths: parameter paths (rotorjax.model.parameter_paths), one per column.
        values: (members x paths) parameter values.
        profile, coupling, settings, t_end: as for :func:`rotorjax.dynamics.runup.simulate`.
        recorders: one recorder per member (default: MemoryRecorders); a recorder that
            holds a run of that member continues it (finished and stopped members stay).
        where: a name per member's recorder for messages (default ``member <i>``).
        batch_size: slots of the compiled batch (default: the members; more pads with
            copies, so that batches of other sizes reuse one compiled solve).
        devices: devices to shard the batch over (default ``jax.devices()``).
        housings: a coupled sweep over housing designs: one reduced housing per member
            (``rotorjax.ReducedHousing``, all with one number of modes), which member
            ``i`` runs with in place of the model's.
        parameters: a dict per member for its result file's record (default: its values
            at ``paths``; e.g. with the housing values that made its housing).
        pin: on one device, step on one CPU core after the first segment (which compiles
            the batched solve with every core), as :func:`rotorjax.dynamics.runup.simulate`;
            the affinity is restored when the call returns. Ignored for several devices
            (each needs its core).

    Returns one :class:`rotorjax.dynamics.runup.RunOutcome` per member. Ctrl-C records
    ``interrupted`` for every unfinished member and raises
    :class:`rotorjax.dynamics.runup.RunUpInterrupted`.
    """
    profile = LinearRamp() if profile is None else profile
    settings = SolverSettings() if settings is None else settings
    t_end = check_t_end(profile.t_end if t_end is None else t_end)
    coupling = Coupling.parse(coupling).dynamics
    paths = list(paths)
    values = check_values(model, paths, values)
    n = len(values)
    recorders = [MemoryRecorder() for _ in range(n)] if recorders is None else list(recorders)
    where = [f"member {i}" for i in range(n)] if where is None else list(where)
    if len(recorders) != n or len(where) != n:
        raise ValueError(f"simulate_sweep: {n} members, {len(recorders)} recorders")
    devices = list(jax.devices() if devices is None else devices)
    slots = max(n, batch_size or 0)
    slots = -(-slots // len(devices)) * len(devices)  # a whole shard per device

    if housings is not None:
        housings = list(housings)
        if len(housings) != n:
            raise ValueError(f"simulate_sweep: {n} members, {len(housings)} housings")
        if coupling is not Coupling.COUPLED:
            raise ValueError(f"simulate_sweep: housings= is for coupled sweeps (this one is "
                             f"{coupling.value})")
    parameters = ([dict(zip(paths, row.tolist())) for row in values] if parameters is None
                  else [dict(p) for p in parameters])
    stacked = None if housings is None else stack_housings(housings, where)
    systems = batched_systems(model, paths, values, coupling, stacked)
    host = jax.tree_util.tree_map(lambda a: np.asarray(a) if eqx.is_array(a) else a, systems)
    shared, batched = split_shared(systems)
    n_segments, segment, n_per_segment = sample_grid(profile, t_end, settings)
    y_init, first = jax.tree_util.tree_map(np.asarray, _initial(systems, profile))

    members = []
    for i in range(n):
        member_model = set_parameters(model, paths, values[i]) if paths else model
        if housings is not None:
            member_model = _with_housing(member_model, housings[i])
        meta = run_meta(member_model, profile, settings, coupling, t_end, take(host, i))
        meta.attrs["sweep_member"] = {"index": i, "parameters": parameters[i]}
        member = _Member(meta, recorders[i])
        stored = recorders[i].start(meta)
        if stored is None or not _stored_member(member, stored, where[i]):
            member.state = y_init[i]
            recorders[i].append(np.zeros(1), {k: v[i][None] for k, v in first.items()},
                                member.checkpoint())
        members.append(member)

    wall_start = time.perf_counter()
    start_segment = min((m.segment for m in members if not m.done), default=n_segments)
    bar = tqdm(total=n_segments, initial=start_segment + 1, disable=not progress,
               unit="seg", desc=f"sweep ({n} members)", dynamic_ncols=True)

    def info(m):
        return {"status": m.status, "message": m.message,
                "wall_time_s": time.perf_counter() - wall_start, **m.stats}

    pinned, is_pinned = contextlib.ExitStack(), False
    try:
        for k in range(start_segment + 1, n_segments):
            active = [i for i, m in enumerate(members) if not m.done and m.segment == k - 1]
            if not active:
                bar.update(1)
                continue
            slot_member = np.array([i if i in active else active[0] for i in range(n)]
                                   + [active[0]] * (slots - n))
            live = np.array([i in active for i in range(n)] + [False] * (slots - n))
            y0 = np.stack([members[i].state for i in slot_member])
            t0, t1 = k * segment, (k + 1) * segment
            ts = t0 + segment * np.arange(1, n_per_segment + 1) / n_per_segment
            ts[-1] = t1
            sol = _batched_segment(shared, take(batched, jnp.asarray(slot_member)), profile,
                                   jnp.asarray(y0), jnp.asarray(live), jnp.asarray(t0),
                                   jnp.asarray(t1),
                                   jnp.asarray(ts), settings, tuple(devices))
            sol = jax.tree_util.tree_map(lambda a: np.asarray(a) if eqx.is_array(a) else a,
                                         sol)
            for i in active:
                m, sol_i, system_i = members[i], take(sol, i), take(host, i)
                m.stats["num_steps"] += int(sol_i.num_steps)
                m.stats["num_rejected"] += int(sol_i.num_rejected_steps)
                status, seg_t, channels, y_end, t_stop = finish_segment(
                    system_i, profile, jnp.asarray(m.state), sol_i)
                m.recorder.append(seg_t, channels, Checkpoint(k, y_end, **m.stats))
                m.segment, m.state = k, np.asarray(y_end)  # committed
                if status != "ok":
                    m.status, m.done = status, True
                    m.message = _stop_message(status, system_i, profile, sol_i,
                                              m.meta.bearings, t_stop)
                    m.recorder.finish(status, info(m))
            if pin and len(devices) == 1 and not is_pinned:  # compiled: step on one core
                pinned.enter_context(one_core())
                is_pinned = True
            bar.update(1)
            bar.set_postfix(running=sum(not m.done for m in members),
                            speed=f"{float(profile.speed_hz(t1)):.0f}Hz")
    except KeyboardInterrupt:
        bar.close()
        running = [m for m in members if not m.done]
        for m in running:
            m.status = "interrupted"
            m.message = (f"sweep interrupted: member kept up to t = "
                         f"{(m.segment + 1) * segment:.6f} s")
            m.recorder.finish("interrupted", info(m))
        t = (min((m.segment for m in running), default=n_segments - 1) + 1) * segment
        raise RunUpInterrupted(f"sweep interrupted at t = {t:.6f} s (every member's "
                               "committed segments kept)", t) from None
    finally:
        pinned.close()
    bar.close()
    for m in members:
        if not m.done:
            m.status, m.done = "ok", True
            m.recorder.finish("ok", info(m))
    return [RunOutcome(m.status, info(m), m.state, m.meta) for m in members]
