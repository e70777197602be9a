"""How fast is the run-up, in rotorjax and in SciPy's solve_ivp on the same equations?

For each window [t0, t1] of the default run-up (0 -> 3500 Hz in 10 s; by default
0.05 s starting at t = 1.0 s, 350 Hz, and at t = 6.0 s, 2100 Hz) it starts every method
from the same scaled state, by default the state a rotorjax run-up reaches at t0
(``run_up(..., t_end=t0)``, ``final_state``; ``--quick``: the centred state, rings
spinning at the centred ring speed ratio), with the same rtol/atol on the same scaled
state, and prints wall time, steps, right-hand-side (RHS) evaluations and time per step:

- ``rotorjax <solver>``: the run-up's own compiled window solve (``solve_window``,
  Rodas5P, Kvaerno5 and Tsit5 by default), compile time measured apart from the run;
- ``scipy LSODA/BDF + numpy``: ``RunUpSystem.vector_field`` rewritten with NumPy on the
  system's matrices, the film physics from ``short_bearing_force(..., xp=numpy)`` and
  ``film_torques``; Jacobians by SciPy's finite differences;
- ``+ numba``: the same RHS as one ``@njit`` function (if numba imports);
- ``+ jax rhs``: the jitted JAX RHS called from SciPy once per evaluation (the
  per-call overhead); ``+ jax jac`` adds a jitted forward-mode Jacobian.

The journal displacements (in inner-clearance units) at t1 are compared with a tight
reference (SciPy DOP853, rtol 1e-11, on the numba RHS, or the NumPy one without numba):
the timings compare like with like only where the deviations are small. ``--full``
runs the complete 10 s run-up with ``run_up`` for each rotorjax solver (minutes).

RHS evaluations: SciPy's are counted by a wrapper around the RHS (finite-difference
Jacobian columns included). rotorjax's are counted in a second, untimed solve whose
vector field ticks a host counter (``jax.debug.callback``); a Jacobian by forward-mode
AD there counts as one evaluation (it is one batched evaluation in the compiled code).
SciPy does not report rejected steps, so its ``steps`` are accepted steps only.

Run: ``python benchmarks/runup.py`` (a short check: ``--quick --duration 0.01``);
``--help`` for the options.
"""

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from importlib.metadata import version

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

import rotorjax  # noqa: F401  (enables float64)
from rotorjax import presets
from rotorjax.dynamics.runup import sample_grid
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import LinearRamp
from rotorjax.dynamics.system import OMEGA_REF, RunUpSystem, build_system
from rotorjax.io.runs import run_up
from rotorjax.model.films import (
    _RHO_SQ_TINY,
    SATURATION_ECCENTRICITY,
    film_torques,
    short_bearing_force,
)

try:
    import numba
except ImportError:
    numba = None

REFERENCE_RTOL, REFERENCE_ATOL = 1e-11, 1e-13
RHS_CHECK_RTOL = 1e-10  # NumPy / numba RHS vs the JAX RHS, relative to the largest entry


# -- the right-hand side in NumPy -------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class NumpyConstants:
    """The constants of ``RunUpSystem.vector_field`` (rigid shells, LinearRamp) as NumPy arrays."""

    n_rotor: int
    rotor_dynamics: np.ndarray  # dv/dt = rotor_dynamics @ inputs + rotor_constant (system.py)
    rotor_constant: np.ndarray
    journal_map: np.ndarray  # (2 nb, n): journal position [m] = journal_map @ z
    clearance_inner: np.ndarray  # (nb,) and the other film constants per bearing
    force_coef_inner: np.ndarray
    couette_inner: np.ndarray
    clearance_outer: np.ndarray
    force_coef_outer: np.ndarray
    couette_outer: np.ndarray
    ring_mass: np.ndarray
    ring_inertia: np.ndarray
    free: np.ndarray  # (nb,) 0.0 for a semi-floating (locked) ring, else 1.0
    gravity: float
    length_scale: float
    speed_hz_start: float
    rate_hz_per_s: float
    duration: float

    @classmethod
    def from_system(cls, system: RunUpSystem, profile: LinearRamp):
        if system.layout.n_housing:
            raise ValueError("the NumPy baselines cover rigid bearing shells only")
        if not isinstance(profile, LinearRamp):
            raise ValueError("the NumPy baselines cover the LinearRamp profile only")

        def arr(v):
            return np.ascontiguousarray(np.asarray(v, dtype=float))

        bearings = system.bearings
        return cls(
            n_rotor=system.layout.n_rotor,
            rotor_dynamics=arr(system.rotor_dynamics), rotor_constant=arr(system.rotor_constant),
            journal_map=arr(system.journal_map),
            clearance_inner=arr([b.inner.clearance for b in bearings]),
            force_coef_inner=arr([b.inner.force_coefficient for b in bearings]),
            couette_inner=arr([b.inner.couette_coefficient for b in bearings]),
            clearance_outer=arr([b.outer.clearance for b in bearings]),
            force_coef_outer=arr([b.outer.force_coefficient for b in bearings]),
            couette_outer=arr([b.outer.couette_coefficient for b in bearings]),
            ring_mass=arr([b.ring_mass for b in bearings]),
            ring_inertia=arr([b.ring_inertia for b in bearings]),
            free=arr([0.0 if b.semi_floating else 1.0 for b in bearings]),
            gravity=float(system.gravity), length_scale=float(system.length_scale),
            speed_hz_start=float(profile.speed_hz_start),
            rate_hz_per_s=float(profile.rate_hz_per_s), duration=float(profile.duration),
        )

    def speed(self, t):
        """(omega, domega, angle) of the LinearRamp (rotorjax.dynamics.speed.LinearRamp)."""
        tc = min(max(t, 0.0), self.duration)
        omega = 2.0 * np.pi * (self.speed_hz_start + self.rate_hz_per_s * tc)
        domega = 2.0 * np.pi * self.rate_hz_per_s if 0.0 <= t <= self.duration else 0.0
        revolutions = (self.speed_hz_start * tc + 0.5 * self.rate_hz_per_s * tc**2
                       + (self.speed_hz_start + self.rate_hz_per_s * self.duration)
                       * max(t - self.duration, 0.0))
        return omega, domega, 2.0 * np.pi * revolutions

    def journal_displacement(self, x):
        """Journal (x, y) per bearing in inner-clearance units, from the scaled state."""
        journal_pos = (self.journal_map @ x[: self.n_rotor]).reshape(-1, 2)
        return journal_pos / self.clearance_inner[:, None]


def numpy_rhs(c: NumpyConstants):
    """``RunUpSystem.vector_field`` rewritten in NumPy (same equations, see system.py)."""
    n, nb, L, w0 = c.n_rotor, len(c.ring_mass), c.length_scale, OMEGA_REF
    weight = np.stack([np.zeros(nb), -c.gravity * c.ring_mass], axis=-1)

    def rhs(t, x):
        omega, domega, angle = c.speed(t)
        z, v = x[:n], x[n:2 * n]
        v_ring = x[2 * n + 2 * nb:2 * n + 4 * nb]
        ring_pos = L * x[2 * n:2 * n + 2 * nb].reshape(nb, 2)
        ring_vel = L * w0 * v_ring.reshape(nb, 2)
        ring_spin = c.free * w0 * x[2 * n + 4 * nb:]
        journal_pos = (c.journal_map @ z).reshape(nb, 2)
        journal_vel = w0 * (c.journal_map @ v).reshape(nb, 2)

        rel = (journal_pos - ring_pos) / c.clearance_inner[:, None]
        rel_d = (journal_vel - ring_vel) / c.clearance_inner[:, None]
        inner = short_bearing_force(rel[:, 0], rel[:, 1], rel_d[:, 0], rel_d[:, 1],
                                    omega + ring_spin, c.force_coef_inner, xp=np)
        _, inner_torque_ring = film_torques(
            rel[:, 0], rel[:, 1], inner.force_x, inner.force_y, inner.inv_sqrt_q, omega, ring_spin,
            c.couette_inner, c.clearance_inner)
        ecc = ring_pos / c.clearance_outer[:, None]
        ecc_d = ring_vel / c.clearance_outer[:, None]
        outer = short_bearing_force(ecc[:, 0], ecc[:, 1], ecc_d[:, 0], ecc_d[:, 1], ring_spin,
                                    c.force_coef_outer, xp=np)
        outer_torque_ring, _ = film_torques(
            ecc[:, 0], ecc[:, 1], outer.force_x, outer.force_y, outer.inv_sqrt_q, ring_spin, 0.0,
            c.couette_outer, c.clearance_outer)
        on_journal = np.stack([inner.force_x, inner.force_y], axis=-1)
        on_ring = np.stack([outer.force_x, outer.force_y], axis=-1) - on_journal

        cos, sin = np.cos(angle), np.sin(angle)
        unbalance = [omega**2 * cos + domega * sin, omega**2 * sin - domega * cos]
        inputs = np.concatenate([z, domega * z, v, omega * v, on_journal.ravel(), unbalance])
        dv = c.rotor_dynamics @ inputs + c.rotor_constant
        ring_acc = (on_ring + weight) / c.ring_mass[:, None]
        ring_spin_acc = c.free * (inner_torque_ring + outer_torque_ring) / c.ring_inertia
        return np.concatenate([w0 * v, dv, w0 * v_ring, ring_acc.ravel() / (L * w0),
                               ring_spin_acc / w0])

    return rhs


# -- the right-hand side in numba -------------------------------------------------------
def numba_rhs(c: NumpyConstants):
    """The NumPy RHS as one ``@njit`` function (None without numba)."""
    if numba is None:
        return None
    film_force = _numba_film_force()
    # pure arithmetic: numba compiles the same source. error_model="numpy" everywhere: a
    # trial stage that overflows gives inf (and a rejected step) as in NumPy, no exception
    torques = numba.njit(film_torques, error_model="numpy")
    n, nb, L, w0 = c.n_rotor, len(c.ring_mass), c.length_scale, OMEGA_REF
    q_sat = 1.0 - SATURATION_ECCENTRICITY**2

    @numba.njit(error_model="numpy")
    def kernel(omega, domega, angle, x, rotor_dynamics, rotor_constant, journal_map, c_in,
               k_in, cc_in, c_out, k_out, cc_out, ring_mass, ring_inertia, free, gravity):
        z, v = x[:n], x[n:2 * n]
        journal_pos = journal_map @ z
        journal_vel = w0 * (journal_map @ v)
        inputs = np.empty(rotor_dynamics.shape[1])
        inputs[:n] = z
        inputs[n:2 * n] = domega * z
        inputs[2 * n:3 * n] = v
        inputs[3 * n:4 * n] = omega * v
        out = np.empty(x.size)
        base = 2 * n
        for b in range(nb):
            rx, ry = L * x[base + 2 * b], L * x[base + 2 * b + 1]
            vx, vy = L * w0 * x[base + 2 * nb + 2 * b], L * w0 * x[base + 2 * nb + 2 * b + 1]
            spin = free[b] * w0 * x[base + 4 * nb + b]
            jx, jy = journal_pos[2 * b], journal_pos[2 * b + 1]
            jvx, jvy = journal_vel[2 * b], journal_vel[2 * b + 1]
            X, Y = (jx - rx) / c_in[b], (jy - ry) / c_in[b]
            fix, fiy, sq = film_force(X, Y, (jvx - vx) / c_in[b], (jvy - vy) / c_in[b],
                                      omega + spin, k_in[b], q_sat)
            t_ring_in = torques(X, Y, fix, fiy, sq, omega, spin, cc_in[b], c_in[b])[1]
            X, Y = rx / c_out[b], ry / c_out[b]
            fox, foy, sq = film_force(X, Y, vx / c_out[b], vy / c_out[b], spin, k_out[b], q_sat)
            t_ring_out = torques(X, Y, fox, foy, sq, spin, 0.0, cc_out[b], c_out[b])[0]
            inputs[4 * n + 2 * b] = fix
            inputs[4 * n + 2 * b + 1] = fiy
            out[base + 2 * b] = w0 * x[base + 2 * nb + 2 * b]
            out[base + 2 * b + 1] = w0 * x[base + 2 * nb + 2 * b + 1]
            out[base + 2 * nb + 2 * b] = (fox - fix) / ring_mass[b] / (L * w0)
            out[base + 2 * nb + 2 * b + 1] = ((foy - fiy) / ring_mass[b] - gravity) / (L * w0)
            out[base + 4 * nb + b] = free[b] * (t_ring_in + t_ring_out) / ring_inertia[b] / w0
        inputs[4 * n + 2 * nb] = omega**2 * np.cos(angle) + domega * np.sin(angle)
        inputs[4 * n + 2 * nb + 1] = omega**2 * np.sin(angle) - domega * np.cos(angle)
        out[:n] = w0 * v
        out[n:2 * n] = rotor_dynamics @ inputs + rotor_constant
        return out

    constants = (c.rotor_dynamics, c.rotor_constant, c.journal_map, c.clearance_inner,
                 c.force_coef_inner, c.couette_inner, c.clearance_outer, c.force_coef_outer,
                 c.couette_outer, c.ring_mass, c.ring_inertia, c.free, c.gravity)

    def rhs(t, x):
        # contiguous x: SciPy's finite differences pass strided columns, which numba
        # would otherwise compile a second specialisation for inside a timed run
        return kernel(*c.speed(float(t)), np.ascontiguousarray(x, dtype=float), *constants)

    return rhs


def _numba_film_force():
    """The short-bearing film force as a scalar ``@njit`` function.

    The one copy of the formula of ``rotorjax.model.films.short_bearing_force`` (and its
    contact saturation), kept for this baseline only because numba cannot compile the
    array-namespace version; ``check_rhs`` asserts that it equals the JAX RHS.
    """

    @numba.njit(error_model="numpy")
    def film_force(X, Y, Xd, Yd, w, k, q_sat):
        eps_sq = X * X + Y * Y
        if eps_sq > SATURATION_ECCENTRICITY**2:
            q = q_sat**2 / (2.0 * q_sat - 1.0 + eps_sq)
            shrink = np.sqrt((1.0 - q) / eps_sq)
            X, Y = shrink * X, shrink * Y
        else:
            q = 1.0 - eps_sq
        u = w * X - 2.0 * Yd
        v = w * Y + 2.0 * Xd
        rho_sq = u * u + v * v
        if rho_sq > _RHO_SQ_TINY:
            rho = np.sqrt(rho_sq)
            inv_rho = 1.0 / rho
        else:
            rho, inv_rho = 0.0, 1.0
        s1 = 2.0 * (X * Xd + Y * Yd) * inv_rho
        s2 = -(X * u + Y * v) * inv_rho
        sqrt_q = np.sqrt(q)
        G = (2.0 / sqrt_q) * (0.5 * np.pi + np.arctan(s1 / sqrt_q))
        V = (2.0 + s1 * G) / q
        S = s2 / (1.0 - s2 * s2)
        radial = 3.0 * rho * V
        scale = -k / q
        return (scale * (X * radial + v * G + 2.0 * u * S),
                scale * (Y * radial - u * G + 2.0 * v * S), 1.0 / sqrt_q)

    return film_force


def jax_rhs(system, profile, t, x):
    """The jitted JAX RHS and its forward-mode Jacobian as NumPy callables, compiled at (t, x).

    ``t`` is passed on as a Python float, so that SciPy's NumPy scalars do not trigger
    a second compilation inside a timed run.
    """
    field = jax.jit(lambda t, x: system.vector_field(t, x, profile))
    jac = jax.jit(jax.jacfwd(lambda t, x: system.vector_field(t, x, profile), argnums=1))

    def rhs(t, x):
        return np.asarray(field(float(t), x))

    def rhs_jac(t, x):
        return np.asarray(jac(float(t), x))

    rhs(t, x)
    rhs_jac(t, x)
    return rhs, rhs_jac


def check_rhs(name, rhs, reference, t, states):
    """Assert that ``rhs`` equals the JAX ``reference`` RHS at each of ``states``."""
    for x in states:
        want = np.asarray(reference(t, x))
        got = rhs(t, np.asarray(x))
        error = np.max(np.abs(got - want)) / np.max(np.abs(want))
        if not error < RHS_CHECK_RTOL:
            raise AssertionError(f"{name} RHS differs from the JAX RHS: {error:.2e} relative")


def time_per_call(rhs, t, x, calls=2000):
    rhs(t, x)
    start = time.perf_counter()
    for _ in range(calls):
        rhs(t, x)
    return (time.perf_counter() - start) / calls


# -- the methods ------------------------------------------------------------------------
class Counted:
    """An RHS that counts its calls."""

    def __init__(self, rhs):
        self.rhs, self.calls = rhs, 0

    def __call__(self, t, x):
        self.calls += 1
        return self.rhs(t, x)


def log(message):
    """Progress on stderr (the table goes to stdout)."""
    print(f"[{time.strftime('%H:%M:%S')}] {message}", file=sys.stderr, flush=True)


def run_scipy(name, method, rhs, y0, t0, t1, rtol, atol, jac=None):
    log(f"{name} ...")
    counted = Counted(rhs)
    options = {} if jac is None else {"jac": jac}
    start = time.perf_counter()
    sol = solve_ivp(counted, (t0, t1), np.asarray(y0), method=method, rtol=rtol, atol=atol,
                    **options)
    wall = time.perf_counter() - start
    steps = len(sol.t) - 1
    return {"method": name, "wall_s": wall, "compile_s": None, "steps": steps, "rejected": None,
            "rhs_evals": counted.calls, "jacobians": int(sol.njev),
            "us_per_step": 1e6 * wall / max(steps, 1),
            "status": "ok" if sol.success else sol.message, "y_end": sol.y[:, -1]}


class CountingSystem(RunUpSystem):
    """A RunUpSystem whose vector field ticks a host-side counter on every evaluation."""

    def vector_field(self, t, x, profile):
        jax.debug.callback(_tick, t)
        return super().vector_field(t, x, profile)


_RHS_CALLS = [0]


def _tick(_):
    _RHS_CALLS[0] += 1


def run_rotorjax(solver, system, profile, y0, t0, t1, rtol, atol, compiled, count_rhs):
    log(f"rotorjax {solver} ...")
    settings = SolverSettings(solver=solver, rtol=rtol, atol=atol)
    ts = jnp.array([t1])

    def solve(sys):
        sol = solve_window(sys, profile, y0, t0, t1, ts, settings)
        jax.block_until_ready(sol.y_end)
        return sol

    compile_s = None
    if solver not in compiled:
        start = time.perf_counter()
        solve(system)
        compile_s = time.perf_counter() - start
        compiled.add(solver)
    start = time.perf_counter()
    sol = solve(system)
    wall = time.perf_counter() - start
    if compile_s is not None:
        compile_s -= wall
    rhs_evals = None
    if count_rhs:
        counting = CountingSystem(**{f.name: getattr(system, f.name)
                                     for f in dataclasses.fields(system)})
        _RHS_CALLS[0] = 0
        counted = solve(counting)
        jax.effects_barrier()
        if int(counted.num_steps) != int(sol.num_steps):
            raise AssertionError("the counting solve took other steps than the timed one")
        rhs_evals = _RHS_CALLS[0]
    steps = int(sol.num_steps)
    status = "ok" if sol.result == dfx.RESULTS.successful else str(sol.result)
    if status != "ok":
        status += f" at t = {float(sol.t_end):.6f} s"
    return {"method": f"rotorjax {solver}", "wall_s": wall, "compile_s": compile_s,
            "steps": steps, "rejected": int(sol.num_rejected_steps), "rhs_evals": rhs_evals,
            "jacobians": None, "us_per_step": 1e6 * wall / max(steps, 1), "status": status,
            "y_end": np.asarray(sol.y_end)}


# -- start states -----------------------------------------------------------------------
def start_state(model, system, profile, t0, quick, runup_solver, cache):
    """The scaled state at t0: from a run-up (cached in ``cache``), or centred (quick)."""
    if quick or t0 == 0.0:
        ratios = np.array([float(b.centred_ring_speed_ratio) for b in system.bearings])
        x = np.array(system.initial_state())
        x[system.layout.slices()["w_ring"]] = ratios * float(profile.omega(t0)) / OMEGA_REF
        return x, "centred" if t0 == 0.0 else "centred, rings at the centred speed ratio"
    key = f"{runup_solver}_t0={t0!r}"
    stored = dict(np.load(cache)) if cache and os.path.exists(cache) else {}
    if key in stored:
        return stored[key], f"run-up ({runup_solver}, cached)"
    log(f"run-up to t0 = {t0} s with {runup_solver} for the start state ...")
    result = run_up(model, profile, settings=SolverSettings(solver=runup_solver), t_end=t0,
                    progress=True)
    if result.status != "ok":
        raise RuntimeError(f"the run-up to t0 = {t0} s stopped: {result.status}")
    state = np.asarray(result["final_state"])
    if cache:
        np.savez(cache, **stored, **{key: state})
    return state, f"run-up ({runup_solver})"


# -- one window -------------------------------------------------------------------------
def bench_window(model, system, profile, t0, t1, args, compiled):
    y0, origin = start_state(model, system, profile, t0, args.quick, args.runup_solver,
                             args.state_cache)
    constants = NumpyConstants.from_system(system, profile)
    rhs_np = numpy_rhs(constants)
    rhs_nb = numba_rhs(constants)
    rhs_jax, jac_jax = jax_rhs(system, profile, t0, y0)
    rng = np.random.default_rng(0)
    states = [y0, y0 + 0.05 * rng.standard_normal(y0.size)]
    check_rhs("NumPy", rhs_np, rhs_jax, t0, states)
    per_call = {"numpy": time_per_call(rhs_np, t0, y0), "jax call": time_per_call(rhs_jax, t0, y0)}
    if rhs_nb is not None:
        check_rhs("numba", rhs_nb, rhs_jax, t0, states)
        per_call["numba"] = time_per_call(rhs_nb, t0, y0, calls=20000)

    rtol, atol = args.rtol, args.atol
    rows = [run_rotorjax(s, system, profile, jnp.asarray(y0), t0, t1, rtol, atol, compiled,
                         not args.no_count_rhs) for s in args.solvers]
    variants = [("numpy", rhs_np, None)]
    if rhs_nb is not None:
        variants.append(("numba", rhs_nb, None))
    variants.append(("jax rhs", rhs_jax, None))
    for method in ("LSODA", "BDF"):
        for label, rhs, jac in variants:
            rows.append(run_scipy(f"scipy {method} + {label}", method, rhs, y0, t0, t1, rtol,
                                  atol, jac))
    rows.append(run_scipy("scipy BDF + jax rhs + jax jac", "BDF", rhs_jax, y0, t0, t1, rtol,
                          atol, jac_jax))

    with np.errstate(over="ignore", invalid="ignore"):  # overflowing trial stages: rejected
        reference = run_scipy("reference DOP853", "DOP853", rhs_nb or rhs_np, y0, t0, t1,
                              REFERENCE_RTOL, REFERENCE_ATOL)
    ref_journal = constants.journal_displacement(reference["y_end"])
    for row in rows:
        deviation = constants.journal_displacement(row.pop("y_end")) - ref_journal
        row["max_deviation"] = float(np.max(np.abs(deviation)))
    reference.pop("y_end")
    return {"t0": t0, "t1": t1, "speed_hz": [float(profile.speed_hz(t)) for t in (t0, t1)],
            "start_state": origin, "rhs_us_per_call": {k: 1e6 * v for k, v in per_call.items()},
            "reference": reference, "rows": rows,
            "reference_journal_disp": ref_journal.tolist()}


def _peak_rss_mb():
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def full_rotorjax(model, profile, solver, rtol, atol):
    """The main job's solve: ``run_up`` of the whole profile (70 kHz output), in memory."""
    system = build_system(model)
    settings = SolverSettings(solver=solver, rtol=rtol, atol=atol)
    _, _, n_per_segment = sample_grid(profile, profile.t_end, settings)
    start = time.perf_counter()
    warm_up = solve_window(system, profile, system.initial_state(), 0.0, 1e-6,
                           jnp.linspace(1e-6 / n_per_segment, 1e-6, n_per_segment), settings)
    jax.block_until_ready(warm_up.y_end)
    compile_s = time.perf_counter() - start
    result = run_up(model, profile, settings=settings, progress=False)
    info = result.attr("run_info")
    steps = int(info["num_steps"])
    return {"method": f"rotorjax {solver} run_up", "wall_s": info["wall_time_s"],
            "compile_s": compile_s, "steps": steps, "rejected": int(info["num_rejected"]),
            "rhs_evals": None, "us_per_step": 1e6 * info["wall_time_s"] / max(steps, 1),
            "status": result.status}


def full_scipy(model, profile, rtol, atol):
    """SciPy ``solve_ivp(LSODA)`` with the numba RHS over the whole profile, sampled at the
    run-up's output rate (70 kHz), from the same centred start state."""
    system = build_system(model)
    constants = NumpyConstants.from_system(system, profile)
    rhs = numba_rhs(constants)
    if rhs is None:
        raise SystemExit("the full SciPy run needs numba (pip install '.[bench]')")
    settings = SolverSettings(rtol=rtol, atol=atol)
    n_segments, segment, n_per_segment = sample_grid(profile, profile.t_end, settings)
    t_eval = np.linspace(0.0, profile.t_end, n_segments * n_per_segment + 1)
    # The same equations as rotorjax's: checked at the start and at a generic state
    # (rings off centre and spinning, every film loaded) before anything is timed.
    start_state = np.asarray(system.initial_state())
    generic = start_state + 0.3 * np.random.default_rng(0).standard_normal(start_state.size)
    field = jax.jit(lambda t, x: system.vector_field(t, x, profile))
    check_rhs("numba", rhs, field, 5.0, [start_state, generic])
    counted = Counted(rhs)
    counted(0.0, start_state)  # numba compiles here, not in the run
    counted.calls = 0
    start = time.perf_counter()
    sol = solve_ivp(counted, (0.0, profile.t_end), np.asarray(system.initial_state()),
                    method="LSODA", rtol=rtol, atol=atol, t_eval=t_eval)
    wall = time.perf_counter() - start
    return {"method": "scipy LSODA + numba", "wall_s": wall, "compile_s": None, "steps": None,
            "rejected": None, "rhs_evals": counted.calls, "us_per_step": None,
            "status": "ok" if sol.success else sol.message}


def bench_full(model, profile, args):
    """The whole run-up, rotorjax and SciPy LSODA + numba, each ``--repeat`` times in a
    fresh process pinned to one core (``taskset``, where available): wall times exclude
    compiling; peak memory is each process's maximum resident set size."""
    import subprocess
    import tempfile

    methods = [f"rotorjax:{s}" for s in args.solvers] + ["scipy:LSODA"]
    runs = {m: [] for m in methods}
    for repeat in range(args.repeat):
        for method in methods:  # alternate the methods: drifting machine load hits both
            log(f"full run-up {method} ({repeat + 1}/{args.repeat}) ...")
            with tempfile.NamedTemporaryFile(suffix=".json") as out:
                command = [sys.executable, __file__, "--full-child", method,
                           "--rtol", str(args.rtol), "--atol", str(args.atol),
                           "--json", out.name]
                if args.pin_core is not None and hasattr(os, "sched_setaffinity"):
                    command = ["taskset", "-c", str(args.pin_core), *command]
                subprocess.run(command, check=True)
                with open(out.name) as f:
                    runs[method].append(json.load(f))
    rows = []
    for results in runs.values():
        row = dict(results[0])
        row["wall_s"] = float(np.median([r["wall_s"] for r in results]))
        row["wall_s_all"] = [r["wall_s"] for r in results]
        row["peak_rss_mb"] = float(np.median([r["peak_rss_mb"] for r in results]))
        if row["steps"]:
            row["us_per_step"] = 1e6 * row["wall_s"] / row["steps"]
        rows.append(row)
    reference = next(r for r in rows if r["method"].startswith("scipy"))
    for row in rows:
        row["speedup_vs_lsoda_numba"] = reference["wall_s"] / row["wall_s"]
    return {"t_end": float(profile.t_end), "repeats": args.repeat, "pin_core": args.pin_core,
            "rows": rows}


def full_child(method, args):
    model, profile = presets.passenger_car(), LinearRamp()
    kind, name = method.split(":")
    if kind == "rotorjax":
        row = full_rotorjax(model, profile, name, args.rtol, args.atol)
    else:
        row = full_scipy(model, profile, args.rtol, args.atol)
    row["peak_rss_mb"] = _peak_rss_mb()
    with open(args.json, "w") as f:
        json.dump(row, f, default=float)


# -- report -----------------------------------------------------------------------------
def machine_info():
    cpu = "unknown"
    if os.path.exists("/proc/cpuinfo"):
        with open("/proc/cpuinfo") as f:
            names = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
        cpu = names[0] if names else cpu
    packages = ["rotorjax", "jax", "jaxlib", "diffrax", "equinox", "scipy", "numpy", "numba"]
    versions = {}
    for name in packages:
        try:
            versions[name] = version(name)
        except Exception:
            versions[name] = None
    return {"cpu": cpu, "cores": os.cpu_count(), "usable_cores": len(os.sched_getaffinity(0)),
            "device": jax.devices()[0].device_kind, "python": platform.python_version(),
            "versions": versions}


def _fmt(value, spec):
    return "-" if value is None else format(value, spec)


def markdown(report):
    m = report["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable), "
             f"JAX device {m['device']}, Python {m['python']}",
             "Versions: " + ", ".join(f"{k} {v}" for k, v in m["versions"].items() if v),
             f"Model: {report['model']} ({report['n_states']} states); rtol {report['rtol']:g}, "
             f"atol {report['atol']:g} on the scaled state", ""]
    for w in report["windows"]:
        lines += [f"### Window {w['t0']:g} -> {w['t1']:g} s ({w['speed_hz'][0]:.0f} -> "
                  f"{w['speed_hz'][1]:.0f} Hz), start state: {w['start_state']}", "",
                  "| method | wall [s] | compile [s] | steps (rejected) | RHS evals | us/step "
                  "| max deviation [C_i] | status |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
        for r in w["rows"]:
            steps = f"{r['steps']}" + (f" ({r['rejected']})" if r["rejected"] is not None else "")
            lines.append(f"| {r['method']} | {r['wall_s']:.3f} | {_fmt(r['compile_s'], '.2f')} "
                         f"| {steps} | {_fmt(r['rhs_evals'], 'd')} | {r['us_per_step']:.1f} "
                         f"| {r['max_deviation']:.1e} | {r['status']} |")
        ref = w["reference"]
        per_call = ", ".join(f"{k} {v:.1f}" for k, v in w["rhs_us_per_call"].items())
        lines += ["", "SciPy steps are accepted steps (solve_ivp reports no rejections); its RHS "
                  "evals include finite-difference Jacobian columns. rotorjax RHS evals are "
                  "counted in a separate solve; a forward-mode Jacobian counts as one.",
                  "", f"Reference: DOP853 rtol {REFERENCE_RTOL:g}, atol {REFERENCE_ATOL:g}: "
                  f"{ref['wall_s']:.2f} s, {ref['steps']} steps. One RHS call from Python "
                  f"[us]: {per_call}.", ""]
    if report.get("full"):
        f = report["full"]
        pinned = "" if f["pin_core"] is None else f", pinned to core {f['pin_core']}"
        lines += [f"### Full run-up 0 -> {f['t_end']:g} s (median of {f['repeats']}, one "
                  f"process each{pinned}; wall without compiling)", "",
                  "| method | wall [s] | vs LSODA + numba | compile [s] | steps (rejected) "
                  "| RHS evals | us/step | peak memory [MB] | status |",
                  "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- |"]
        for r in f["rows"]:
            steps = "-" if r["steps"] is None else f"{r['steps']} ({r['rejected']})"
            lines.append(f"| {r['method']} | {r['wall_s']:.1f} "
                         f"| {r['speedup_vs_lsoda_numba']:.2f}x | {_fmt(r['compile_s'], '.1f')} "
                         f"| {steps} | {_fmt(r['rhs_evals'], 'd')} "
                         f"| {_fmt(r['us_per_step'], '.1f')} | {r['peak_rss_mb']:.0f} "
                         f"| {r['status']} |")
    return "\n".join(lines)


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t0", type=float, nargs="+", default=[1.0, 6.0],
                   help="window start times [s] (default 1.0 6.0)")
    p.add_argument("--duration", type=float, default=0.05, help="window length [s]")
    p.add_argument("--t1", type=float, nargs="+", default=None,
                   help="window end times [s], one per --t0 (instead of --duration)")
    p.add_argument("--quick", action="store_true",
                   help="start each window from the centred state instead of a run-up")
    p.add_argument("--solvers", nargs="+", default=["Rodas5P", "Kvaerno5", "Tsit5"])
    p.add_argument("--rtol", type=float, default=SolverSettings().rtol)
    p.add_argument("--atol", type=float, default=SolverSettings().atol)
    p.add_argument("--runup-solver", default="Tsit5",
                   help="solver of the run-up to each t0 that gives the start state")
    p.add_argument("--state-cache", default=None,
                   help="an .npz file keeping the start states between invocations")
    p.add_argument("--no-count-rhs", action="store_true",
                   help="skip the extra solve that counts rotorjax's RHS evaluations")
    p.add_argument("--full", action="store_true",
                   help="also run the full 10 s run-up, rotorjax (--solvers) and SciPy LSODA + "
                        "numba, each in its own process (slow)")
    p.add_argument("--full-only", action="store_true", help="--full without the windows")
    p.add_argument("--repeat", type=int, default=1, help="full run-ups per method (median)")
    p.add_argument("--pin-core", type=int, default=0,
                   help="CPU core the full runs are pinned to (-1: not pinned)")
    p.add_argument("--full-child", default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", default=None, help="write the results to this JSON file")
    args = p.parse_args(argv)
    t1 = args.t1 if args.t1 is not None else [t + args.duration for t in args.t0]
    if len(t1) != len(args.t0):
        p.error("--t1 needs one end time per --t0")
    for a, b in zip(args.t0, t1, strict=True):
        if not b > a >= 0.0:
            p.error(f"window {a} -> {b}: need 0 <= t0 < t1 (--t1 is an absolute end time; "
                    "--duration sets the window length)")
    args.windows = list(zip(args.t0, t1, strict=True))
    args.pin_core = None if args.pin_core < 0 else args.pin_core
    return args


def main(argv=None):
    args = parse_args(argv)
    if args.full_child:
        return full_child(args.full_child, args)
    model = presets.passenger_car()
    profile = LinearRamp()
    system = build_system(model)
    compiled = set()
    report = {"machine": machine_info(),
              "model": "presets.passenger_car()",
              "n_states": system.layout.size, "rtol": args.rtol, "atol": args.atol,
              "windows": [] if args.full_only else
              [bench_window(model, system, profile, t0, t1, args, compiled)
               for t0, t1 in args.windows]}
    if args.full or args.full_only:
        report["full"] = bench_full(model, profile, args)
    print(markdown(report))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2, default=float)


if __name__ == "__main__":
    main()
