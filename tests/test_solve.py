"""solve_window and SolverSettings on their own: solver instances or names, checks."""

import diffrax as dfx
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.presets import jeffcott_floating_ring


@pytest.fixture(scope="module")
def window():
    system = rj.build_system(jeffcott_floating_ring())
    return system, rj.ConstantSpeed(300.0), jnp.linspace(1e-3, 1e-2, 10)


def _end(window, solver):
    system, profile, ts = window
    settings = rj.SolverSettings(solver=solver, rtol=1e-8, atol=1e-10)
    return np.asarray(rj.solve_window(system, profile, system.initial_state(), 0.0, 1e-2, ts,
                                      settings).y_end)


def test_a_solver_instance_is_the_same_solve_as_its_name(window):
    np.testing.assert_array_equal(_end(window, rj.Rodas5P()), _end(window, "Rodas5P"))
    assert rj.SolverSettings(solver=rj.Rodas5P()).as_dict()["solver"] == "Rodas5P"


def test_any_diffrax_solver_instance_runs_and_agrees(window):
    # An explicit solver on the same (mildly stiff, short) window: same state to tolerance.
    reference = _end(window, "Rodas5P")
    np.testing.assert_allclose(_end(window, dfx.Tsit5()), reference, atol=1e-6)


@pytest.mark.parametrize("solver, words", [("Rodas6", "one of"), (5, "got int")])
def test_bad_solvers_are_refused_naming_the_choices(solver, words):
    with pytest.raises(ValueError, match=words):
        rj.SolverSettings(solver=solver)


@pytest.mark.parametrize("field", ["rtol", "atol", "segment_duration"])
def test_non_positive_tolerances_are_refused(field):
    with pytest.raises(ValueError, match=field):
        rj.SolverSettings(**{field: 0.0})


def test_sample_times_outside_the_window_are_refused(window):
    system, profile, ts = window
    with pytest.raises(ValueError, match="sample times must increase inside"):
        rj.solve_window(system, profile, system.initial_state(), 0.0, 5e-3, ts)


def test_the_window_gives_every_channel_of_the_schema_with_its_dimensions(window):
    from rotorjax.dynamics.recorder import CHANNELS

    system, profile, ts = window
    solution = rj.solve_window(system, profile, system.initial_state(), 0.0, 1e-2, ts)
    assert set(solution.channels) == set(CHANNELS)
    for name, channel in CHANNELS.items():
        shape = np.shape(solution.channels[name])
        assert shape[0] == ts.size and len(shape) == 1 + len(channel.dims), name
