"""Run-up engine: physics checks, SciPy cross-check, contact stop, resume.

All tests share one small model structure, one profile type (a constant speed is a
flat LinearRamp) and one sampling so that the compiled segment solve is reused
(compilation dominates the cost of these tests).
"""

import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from shared_models import (  # noqa: F401 (re-exported for older imports)
    GRAVITY,
    SETTINGS,
    interrupt_at_second_segment,
    record_affinity,
    small_turbocharger,
)

import rotorjax as rj
from rotorjax.dynamics import runup as runup_module
from rotorjax.dynamics.recorder import MemoryRecorder, RecorderError
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import LinearRamp
from rotorjax.dynamics.system import build_system
from rotorjax.io.runs import run_up


def _bearing_loads(model):
    """Static reactions of the two bearings (statically determinate rotor)."""
    rotor = model.rotor
    nodes = np.asarray(rotor.shaft.nodes)
    z1, z2 = nodes[model.bearings[0].node], nodes[model.bearings[1].node]
    names = rotor.dof_names
    y = np.array([n.startswith("y") for n in names])
    weights = np.asarray(rotor.M)[np.ix_(y, y)].sum(axis=1) * model.gravity
    z_nodes = nodes[[int(n[1:]) for n in np.array(names)[y]]]
    total = weights.sum()
    moment = (weights * z_nodes).sum()
    w2 = (moment - total * z1) / (z2 - z1)
    return np.array([total - w2, w2])


@pytest.fixture(scope="module")
def settled():
    """A balanced rotor at a constant 60 Hz, run long enough to settle.

    The wheel masses put the centre of mass near the compressor bearing: with the
    default masses the compressor bearing is almost unloaded and whirls (unstable).
    """
    model = small_turbocharger(wheel_masses=(0.1, 0.03))
    return model, run_up(model, LinearRamp(60.0, 60.0, 0.3), settings=SETTINGS,
                         progress=False)


def test_balanced_rotor_settles_to_static_equilibrium_of_each_bearing(settled):
    model, result = settled
    assert result.status == "ok"
    loads = _bearing_loads(model)
    end = result.data.isel(time=-1)
    for i, bearing in enumerate(model.bearings):
        eq = rj.static_equilibrium(bearing, load=loads[i], speed_hz=60.0, gravity=GRAVITY)
        np.testing.assert_allclose(end["eccentricity_inner"].values[i], eq.eccentricity_inner,
                                   rtol=0.02)
        np.testing.assert_allclose(end["eccentricity_outer"].values[i], eq.eccentricity_outer,
                                   rtol=0.02)
        np.testing.assert_allclose(end["ring_speed_hz"].values[i] / 60.0, eq.ring_speed_ratio,
                                   rtol=0.02)
        np.testing.assert_allclose(end["journal_disp"].values[i], eq.journal_position,
                                   atol=0.02 * bearing.inner.clearance)


def test_ring_speed_ratio_is_physical_and_near_small_eccentricity_formula(settled):
    model, result = settled
    ratio = result["ring_speed_hz"].values / result["speed_hz"].values.clip(1e-9)[:, None]
    assert np.all((ratio >= 0.0) & (ratio < 1.0))
    # The lightly loaded turbine bearing runs at small eccentricity: near the RSR formula
    # (its outer film at eps ~0.3 lowers the ratio by ~5 %), the loaded one well below.
    formula = float(model.bearings[1].centred_ring_speed_ratio)
    assert ratio[-1, 1] == pytest.approx(formula, rel=0.06)
    assert ratio[-1, 0] < ratio[-1, 1]


@pytest.mark.parametrize("solver", ["Kvaerno5", "Rodas5P"])
def test_implicit_solvers_agree_with_scipy_radau_on_the_same_right_hand_side(settled, solver):
    model, result = settled
    system = build_system(model)
    profile = LinearRamp(speed_hz_start=60.0, speed_hz_end=560.0, duration=1.0)
    y0 = jnp.asarray(result["final_state"].values)
    t1 = 0.005
    ts = np.linspace(0.0, t1, 11)[1:]
    settings = SolverSettings(solver=solver, rtol=1e-7, atol=1e-9)
    ours = solve_window(system, profile, y0, 0.0, t1, jnp.asarray(ts), settings)
    f = jax.jit(lambda t, y: system.vector_field(t, y, profile))
    jac = jax.jit(jax.jacfwd(lambda t, y: system.vector_field(t, y, profile), argnums=1))
    ref = solve_ivp(lambda t, y: np.asarray(f(t, y)), (0.0, t1), np.asarray(y0), method="Radau",
                    t_eval=ts, jac=lambda t, y: np.asarray(jac(t, y)), rtol=1e-8, atol=1e-9)
    assert ref.success
    journal_ref = np.stack([np.asarray(system.physical(y)["journal_pos"]) for y in ref.y.T])
    np.testing.assert_allclose(ours.channels["journal_disp"], journal_ref,
                               atol=1e-3 * model.bearings[0].inner.clearance)


PROFILE = LinearRamp(0.0, 3500.0, 10.0)  # the run-ups below: one compiled segment solve


def test_contact_stops_the_run_and_a_resume_of_the_stopped_run_is_refused(tmp_path):
    # 300 g drops the rotor onto a film within 9 ms, at a few Hz (2.95 Hz on this ramp;
    # 0.84 Hz on a 100 Hz/s one, the same contact in the turbine bearing's outer film)
    model = small_turbocharger(gravity=300 * GRAVITY)
    path = tmp_path / "contact.h5"
    result = run_up(model, PROFILE, settings=SETTINGS, progress=False, t_end=0.1, out=path)
    assert result.status == "contact"
    info = result.attr("run_info")
    assert "film contact" in info["message"] and "rotor speed" in info["message"]
    assert "turbine bearing" in info["message"] or "compressor bearing" in info["message"]
    last = result.data.isel(time=-1)
    assert float(last["time"]) < 0.1
    eps = np.maximum(last["eccentricity_inner"].values, last["eccentricity_outer"].values)
    assert np.all(np.isfinite(eps)) and eps.max() < 1.2
    # A stopped run stays stopped: the resume says why and leaves the file alone.
    n = result.data.sizes["time"]
    with pytest.raises(rj.RunUpError, match="stopped early .*film contact"):
        run_up(model, PROFILE, settings=SETTINGS, progress=False, t_end=0.1, resume=path)
    again = rj.RunUpResult.load(path)
    assert again.status == "contact" and again.data.sizes["time"] == n


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """An uninterrupted 3-segment run-up into a file, the reference of the fault tests."""
    model = small_turbocharger(unbalance=1e-7)
    path = tmp_path_factory.mktemp("full") / "full.h5"
    full = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, out=path, progress=False)
    assert full.status == "ok"
    return model, full


def _assert_same_run(resumed, full):
    assert resumed.status == "ok"
    np.testing.assert_array_equal(resumed["time"].values, full["time"].values)
    for name in ("journal_disp", "ring_disp", "probe_disp", "ring_speed_hz"):
        np.testing.assert_array_equal(resumed[name].values, full[name].values)
    np.testing.assert_array_equal(resumed["final_state"].values, full["final_state"].values)


def test_resume_after_interruption_equals_uninterrupted_run(tmp_path, monkeypatch, full_run):
    model, full = full_run
    original = interrupt_at_second_segment(monkeypatch)
    with pytest.raises(KeyboardInterrupt, match=r"interrupted at t = 0.020000 s.*1 of 3 segments"):
        run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, out=tmp_path / "part.h5",
               progress=False)
    monkeypatch.setattr(runup_module, "solve_window", original)
    partial = rj.RunUpResult.load(tmp_path / "part.h5")
    assert partial.status == "interrupted"
    assert partial.data.sizes["time"] < full.data.sizes["time"]
    with pytest.raises(rj.RunUpError, match="t_end differs .*0.06 there, 0.08 here"):
        run_up(model, PROFILE, settings=SETTINGS, t_end=0.08, resume=tmp_path / "part.h5",
               progress=False)
    resumed = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, resume=tmp_path / "part.h5",
                     progress=False)
    _assert_same_run(resumed, full)


def test_pin_steps_on_one_core_after_the_compiling_first_segment(monkeypatch, full_run):
    # The first segment compiles the solve (XLA compiles with every core it may use);
    # the others step on one core; the affinity is restored when the run-up returns.
    model, full = full_run
    allowed = os.sched_getaffinity(0)
    seen = record_affinity(monkeypatch)
    pinned = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, progress=False, pin=True)
    assert len(seen) == 3 and seen[0] == allowed
    assert all(len(cores) == 1 and cores <= allowed for cores in seen[1:])
    assert os.sched_getaffinity(0) == allowed
    np.testing.assert_array_equal(pinned["final_state"].values, full["final_state"].values)


def test_ctrl_c_before_the_first_commit_leaves_an_interrupted_run_that_resume_starts_over(
        tmp_path, monkeypatch, full_run):
    """Ctrl-C inside the write of the initial sample: nothing committed; the file says
    interrupted, and resume runs the whole run (equal to an uninterrupted one)."""
    from rotorjax.io.results import HDF5Recorder

    model, full = full_run
    original = HDF5Recorder.append

    def interrupted(self, *args):
        raise KeyboardInterrupt

    monkeypatch.setattr(HDF5Recorder, "append", interrupted)
    with pytest.raises(KeyboardInterrupt, match=r"interrupted at t = 0.000000 s.*0 of 3"):
        run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, out=tmp_path / "part.h5",
               progress=False)
    monkeypatch.setattr(HDF5Recorder, "append", original)
    partial = rj.RunUpResult.load(tmp_path / "part.h5")
    assert partial.status == "interrupted" and partial.data.sizes["time"] == 0
    resumed = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, resume=tmp_path / "part.h5",
                     progress=False)
    _assert_same_run(resumed, full)


def test_failed_write_inside_a_segment_stops_the_run_and_resume_completes_it(tmp_path,
                                                                            monkeypatch,
                                                                            full_run):
    """Disk full inside the second segment's append: samples written, never committed."""
    from rotorjax.io.results import HDF5Recorder, ResultWriteError, ResultWriter

    model, full = full_run
    solves = {"n": 0}
    original = runup_module.solve_window

    def counted(*args, **kwargs):
        solves["n"] += 1
        return original(*args, **kwargs)

    def commit(self, n_samples, number, real=ResultWriter._commit):
        if number == 2:
            raise OSError(28, "No space left on device")
        real(self, n_samples, number)

    monkeypatch.setattr(runup_module, "solve_window", counted)
    monkeypatch.setattr(ResultWriter, "_commit", commit)
    path = tmp_path / "torn.h5"
    recorder = HDF5Recorder(path)
    with pytest.raises(ResultWriteError, match="segment 1 .*No space left on device"):
        runup_module.simulate(model, PROFILE, recorder=recorder, settings=SETTINGS,
                              t_end=0.06, progress=False)
    recorder.close()
    assert solves["n"] == 2  # stopped at the first failed write
    monkeypatch.undo()
    kept = rj.RunUpResult.load(path)
    assert kept.status == "running" and kept.data.sizes["time"] == 1 + 10  # t = 0, segment 0
    np.testing.assert_array_equal(kept["journal_disp"].values, full["journal_disp"].values[:11])
    resumed = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, resume=path,
                     progress=False)
    _assert_same_run(resumed, full)


class FailingRecorder(MemoryRecorder):
    def append(self, time, channels, checkpoint):
        if checkpoint.segment == 1:
            raise RecorderError("injected: the store is gone")
        super().append(time, channels, checkpoint)


def test_a_failing_recorder_stops_the_run_and_an_in_memory_run_continues(full_run):
    model, full = full_run
    recorder = FailingRecorder()
    with pytest.raises(RecorderError, match="injected"):
        runup_module.simulate(model, PROFILE, recorder=recorder, settings=SETTINGS,
                              t_end=0.06, progress=False)
    assert recorder.checkpoint.segment == 0 and len(recorder.time) == 11
    # The same recorder, now working, continues the run from its last segment.
    recorder.__class__ = MemoryRecorder
    outcome = runup_module.simulate(model, PROFILE, recorder=recorder, settings=SETTINGS,
                                    t_end=0.06, progress=False)
    assert outcome.status == "ok" and recorder.status == "ok"
    np.testing.assert_array_equal(recorder.time, full["time"].values)
    np.testing.assert_array_equal(recorder.channels["journal_disp"], full["journal_disp"].values)


def test_a_non_finite_state_is_reported_with_time_and_speed(monkeypatch, full_run):
    import equinox as eqx

    model, _ = full_run
    original = runup_module.solve_window

    def nan_in_second_segment(system, profile, y0, t0, t1, ts, settings):
        sol = original(system, profile, y0, t0, t1, ts, settings)
        if float(t0) > 0:
            sol = eqx.tree_at(lambda s: s.y_end, sol, jnp.full_like(sol.y_end, jnp.nan))
        return sol

    monkeypatch.setattr(runup_module, "solve_window", nan_in_second_segment)
    result = run_up(model, PROFILE, settings=SETTINGS, t_end=0.06, progress=False)
    assert result.status == "non_finite"
    message = result.attr("run_info")["message"]
    assert "non-finite" in message and "t = 0.040000 s" in message and "14.0 Hz" in message
    assert np.isfinite(result["final_state"].values).all()
    assert result.data.sizes["time"] == 21


def test_resume_refuses_a_file_of_another_model(tmp_path):
    model = small_turbocharger()
    run_up(model, LinearRamp(), settings=SETTINGS, t_end=0.02, out=tmp_path / "a.h5",
           progress=False)
    other = small_turbocharger(gravity=2 * GRAVITY)
    with pytest.raises(runup_module.RunUpError, match="model differs .*first at"):
        run_up(other, LinearRamp(), settings=SETTINGS, t_end=0.02, resume=tmp_path / "a.h5",
               progress=False)


def test_vmap_over_unbalance_equals_separate_solves():
    """One batched solve over two unbalance values (a parameter sweep) = two solves."""
    profile = LinearRamp(60.0, 60.0, 0.3)
    ts = jnp.linspace(0.002, 0.02, 10)

    def solve(unbalance):
        system = build_system(small_turbocharger(unbalance=unbalance, wheel_masses=(0.1, 0.03)))
        return solve_window(system, profile, system.initial_state(), 0.0, 0.02, ts, SETTINGS)

    unbalances = jnp.array([1e-7, 5e-7])
    batched = jax.vmap(solve)(unbalances)
    assert batched.channels["journal_disp"].shape == (2, 10, 2, 2)
    for k in range(2):
        single = solve(unbalances[k])
        np.testing.assert_allclose(batched.channels["journal_disp"][k],
                                   single.channels["journal_disp"], rtol=1e-5, atol=1e-11)
    # A larger unbalance gives a larger synchronous orbit of the compressor nose.
    nose = batched.channels["probe_disp"][:, 5:, 0, :]
    spread = nose.max(axis=1) - nose.min(axis=1)
    assert float(spread[1].max()) > float(spread[0].max())


def _window_series(system, profile, y0, t_end, segment=0.02):
    """Chained 10-sample windows (the compiled solve of these tests), probe x, y per sample."""
    times, probe, t0 = [], [], 0.0
    while t0 < t_end - 1e-12:
        ts = jnp.linspace(t0 + segment / 10, t0 + segment, 10)
        sol = solve_window(system, profile, y0, t0, t0 + segment, ts, SETTINGS)
        times.append(np.asarray(ts))
        probe.append(np.asarray(sol.channels["probe_disp"][:, 0, :]))
        y0, t0 = sol.y_end, t0 + segment
    return np.concatenate(times), np.concatenate(probe)


def test_small_unbalance_orbit_matches_the_linearised_unbalance_response(settled):
    """Linear regime at 60 Hz: the synchronous orbit of the time solution equals the
    steady harmonic response of the Jacobian-linearised system, (i W I - A)^-1 b."""
    model, result = settled
    speed_hz, unbalance = 60.0, 2e-7
    omega = 2 * np.pi * speed_hz
    profile = LinearRamp(speed_hz, speed_hz, 0.3)  # constant speed, whatever the duration
    balanced = build_system(model)
    unbalanced = build_system(small_turbocharger(unbalance=unbalance, wheel_masses=(0.1, 0.03)))
    y_eq = jnp.asarray(result["final_state"].values)

    t, probe_unb = _window_series(unbalanced, profile, y_eq, 0.2)
    _, probe_bal = _window_series(balanced, profile, y_eq, 0.2)
    late = t > 0.1
    signal = (probe_unb - probe_bal)[late]
    # Least-squares synchronous component: x(t) = Re(X exp(i W t)) per axis.
    basis = np.stack([np.cos(omega * t[late]), -np.sin(omega * t[late])], axis=1)
    coeffs, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    measured = coeffs[0] + 1j * coeffs[1]

    A = np.asarray(jax.jacfwd(lambda x: balanced.vector_field(0.0, x, profile))(y_eq))
    forcing = np.asarray(unbalanced.vector_field(0.0, y_eq, LinearRamp(speed_hz, speed_hz, 1.0))
                         - balanced.vector_field(0.0, y_eq, profile))
    quarter = np.asarray(unbalanced.vector_field(0.25 / speed_hz, y_eq, profile)
                         - balanced.vector_field(0.25 / speed_hz, y_eq, profile))
    # b(t) = Re(B exp(i W t)): at t = 0, b = Re(B); a quarter period later, b = -Im(B).
    B = forcing - 1j * quarter
    X = np.linalg.solve(1j * omega * np.eye(len(A)) - A, B)
    z = balanced.layout.split(jnp.asarray(X.real))["z_rotor"], balanced.layout.split(
        jnp.asarray(X.imag))["z_rotor"]
    probe_map = np.asarray(balanced.probe_map)[:2]
    predicted = probe_map @ np.asarray(z[0]) + 1j * (probe_map @ np.asarray(z[1]))
    assert np.abs(measured).max() > 1e-9  # a real orbit, not noise
    np.testing.assert_allclose(measured, predicted, rtol=0.03, atol=0.03 * np.abs(predicted).max())
