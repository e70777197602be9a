"""A reduced state means one motion in every build (canonical Craig-Bampton basis).

The fixed-interface modes of an axisymmetric rotor come in degenerate x-z / y-z pairs;
any rotation inside a pair is an eigenbasis, and LAPACK picks different ones under
different compilations. ``canonical_eigenbasis`` fixes the choice; these tests build
the same model eagerly, under ``jit`` (closed over and as an argument) and under
``vmap`` and compare what a saved state would be interpreted by.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import interrupt_at_second_segment, small_turbocharger

from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import LinearRamp
from rotorjax.dynamics.system import build_system
from rotorjax.linalg.eigen import canonical_eigenbasis
from rotorjax.reduction.craig_bampton import craig_bampton

PROFILE = LinearRamp(60.0, 60.0, 0.3)


def _builds(make, model):
    """``make(model)`` eagerly, jitted with the model closed over / as argument, vmapped."""
    return {
        "eager": make(model),
        "jit_closed": jax.jit(lambda: make(model))(),
        "jit_argument": jax.jit(make)(model),
        "vmap": jax.tree_util.tree_map(lambda a: a[1], eqx.filter_vmap(make)(
            jax.tree_util.tree_map(lambda a: jnp.stack([a, a]) if eqx.is_array(a) else a,
                                   model))),
    }


def _assert_same(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_allclose(a, b, rtol=0, atol=rtol * np.max(np.abs(a)))


def test_canonical_basis_does_not_depend_on_the_rotation_inside_a_pair():
    rng = np.random.default_rng(3)
    basis, _ = np.linalg.qr(rng.standard_normal((9, 5)))
    eigenvalues = np.array([1.0, 2.0, 2.0, 2.0, 5.0])
    theta = rng.standard_normal((3, 3))
    rotation, _ = np.linalg.qr(theta)
    rotated = basis.copy()
    rotated[:, 1:4] = basis[:, 1:4] @ rotation
    rotated[:, 4] *= -1.0
    a = canonical_eigenbasis(jnp.asarray(eigenvalues), jnp.asarray(basis))
    b = canonical_eigenbasis(jnp.asarray(eigenvalues), jnp.asarray(rotated))
    np.testing.assert_allclose(a, b, atol=1e-12)
    np.testing.assert_allclose(np.asarray(a).T @ np.asarray(a), np.eye(5), atol=1e-12)
    # Every column is still in its cluster's span.
    span = basis[:, 1:4] @ basis[:, 1:4].T
    np.testing.assert_allclose(span @ np.asarray(a)[:, 1:4], np.asarray(a)[:, 1:4], atol=1e-12)


def test_rotor_basis_is_the_same_in_every_build_and_splits_into_bending_planes():
    model = small_turbocharger()
    interface = [f"{a}{b.node}" for b in model.bearings for a in "xy"]
    bases = _builds(lambda m: craig_bampton(m.rotor, interface, 6).T, model)
    for T in bases.values():
        _assert_same(bases["eager"], T, 1e-9)
    # The degenerate pairs come out as pure x-z and pure y-z modes.
    names = model.rotor.dof_names
    x_plane = np.array([n.startswith(("x", "ry")) for n in names])
    modes = np.asarray(bases["eager"])[:, len(interface):]
    in_x = np.max(np.abs(modes[x_plane]), axis=0)
    in_y = np.max(np.abs(modes[~x_plane]), axis=0)
    assert np.all(np.minimum(in_x, in_y) < 1e-10 * np.maximum(in_x, in_y))
    assert np.sum(in_x > in_y) == 3


def test_run_up_system_and_vector_field_agree_across_builds():
    model = small_turbocharger(unbalance=2e-7)
    y = jnp.asarray(0.3 * np.random.default_rng(0).standard_normal(
        build_system(model).layout.size))

    def build_and_evaluate(m):
        system = build_system(m)
        return (system.vector_field(0.01, y, PROFILE), system.rotor_dynamics,
                system.probe_map, system.rotor_constant)

    builds = _builds(build_and_evaluate, model)
    for outputs in builds.values():
        for reference, value in zip(builds["eager"], outputs):
            _assert_same(reference, value, 1e-8)


def test_a_window_continued_from_a_state_is_the_same_in_every_build():
    model = small_turbocharger(unbalance=2e-7, wheel_masses=(0.1, 0.03))
    settings = SolverSettings(segment_duration=0.02, sample_rate_hz=500.0)
    eager = build_system(model)
    ts = jnp.linspace(0.002, 0.02, 10)
    start = solve_window(eager, PROFILE, eager.initial_state(), 0.0, 0.02, ts, settings)
    y0 = start.y_end  # a state a run-up reached, to be continued by other builds
    traced = jax.jit(lambda: build_system(model))()
    windows = [solve_window(system, PROFILE, y0, 0.02, 0.04, ts + 0.02, settings)
               for system in (eager, traced)]
    np.testing.assert_allclose(windows[1].channels["journal_disp"],
                               windows[0].channels["journal_disp"], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(windows[1].channels["probe_disp"],
                               windows[0].channels["probe_disp"], rtol=1e-6, atol=1e-12)


def test_a_resume_checks_the_reduced_basis_its_state_was_stored_in(monkeypatch):
    """A state travels with the basis it is expressed in: a run whose stored basis
    differs (another reduction) or is missing (files of older versions) is refused."""
    import dataclasses

    from rotorjax.dynamics import runup as runup_module
    from rotorjax.dynamics.recorder import MemoryRecorder

    model = small_turbocharger(wheel_masses=(0.1, 0.03))
    settings = SolverSettings(segment_duration=0.02, sample_rate_hz=500.0)
    recorder = MemoryRecorder()
    interrupt_at_second_segment(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        runup_module.simulate(model, PROFILE, recorder=recorder, settings=settings,
                              t_end=0.06, progress=False)
    monkeypatch.undo()
    basis = np.asarray(recorder.meta.attrs["state_basis"])
    assert basis.shape == (model.rotor.n_dof, build_system(model).layout.n_rotor)
    for stored in (None, (basis * (1 + 1e-3)).tolist()):
        tampered = dataclasses.replace(recorder, meta=dataclasses.replace(
            recorder.meta, attrs={**recorder.meta.attrs, "state_basis": stored}))
        with pytest.raises(runup_module.RunUpError, match="basis"):
            runup_module.simulate(model, PROFILE, recorder=tampered, settings=settings,
                                  t_end=0.06, progress=False)
    # The same basis (another build of the same model) continues.
    runup_module.simulate(model, PROFILE, recorder=recorder, settings=settings, t_end=0.06,
                          progress=False)
    assert recorder.status == "ok"
