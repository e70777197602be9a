"""Sweeps of whole run-ups (rotorjax.sweep): parameter paths, the batched driver, resume.

One small sweep (the Jeffcott floating-ring preset, 3 members, 3 segments of 20 ms
at 300 Hz) is shared by the tests of this module; each member is checked against the
single run-up of its own model (an independent, unbatched computation).
"""

import os
import signal
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import interrupt_at_second_segment, record_affinity

import rotorjax as rj
from rotorjax.dynamics import sweep as sweep_module
from rotorjax.model.parameter_paths import (
    ParameterPathError,
    check_values,
    parameter_paths,
    resolve,
    set_parameters,
)
from rotorjax.presets import jeffcott_floating_ring, passenger_car

PROFILE = rj.LinearRamp(300.0, 500.0, 1.0)
SETTINGS = rj.SolverSettings(segment_duration=0.02, sample_rate_hz=20000.0)
T_END = 0.06
PATHS = ["rotor.unbalances[0].mass_radius", "bearings.inner.clearance"]
# The preset's values; 100 x the unbalance (film contact at 34 ms); a larger clearance.
POINTS = {PATHS[0]: [3e-5, 3e-3, 3e-5], PATHS[1]: [50e-6, 50e-6, 56e-6]}


@pytest.fixture(scope="module")
def model():
    return jeffcott_floating_ring()


@pytest.fixture(scope="module")
def swept(model):
    return rj.sweep(model, POINTS, PROFILE, t_end=T_END, grid=False, settings=SETTINGS,
                    progress=False)


def _single(model, row):
    member = set_parameters(model, PATHS, row)
    return rj.run_up(member, PROFILE, settings=SETTINGS, t_end=T_END, progress=False)


def _assert_same_run(member, single):
    np.testing.assert_array_equal(member["time"].values, single["time"].values)
    for name in ("journal_disp", "ring_disp", "eccentricity_inner", "ring_speed_hz"):
        scale = np.max(np.abs(single[name].values))
        np.testing.assert_allclose(member[name].values, single[name].values, rtol=1e-7,
                                   atol=1e-7 * scale, err_msg=name)


# --- parameter paths ------------------------------------------------------------------


def test_paths_are_spelled_as_in_model_files():
    model = passenger_car()
    every = [leaf.path for leaf in resolve(model, "bearings.inner.clearance")]
    assert every == ["bearings[0].inner.clearance", "bearings[1].inner.clearance"]
    assert [leaf.path for leaf in resolve(model, "bearings[1].outer.viscosity")] == [
        "bearings[1].outer.viscosity"]
    assert len(resolve(model, "rotor.outer_diameters")) == 26  # one per element
    paths = parameter_paths(model)
    for path in ("model.gravity", "rotor.unbalances[1].mass_radius", "rotor.disks[0].Ip",
                 "rotor.material.E", "rotor.outer_diameters[4]"):
        assert path in paths


def test_a_bad_path_is_one_clear_error_naming_the_nearest_valid_ones():
    model = passenger_car()
    with pytest.raises(ParameterPathError, match=r"'bearings.inner.clearence'; nearest "
                       r"valid: bearings.inner.clearance"):
        resolve(model, "bearings.inner.clearence")
    with pytest.raises(ParameterPathError, match=r"rotor.unbalances\[1\].mass_radius"):
        resolve(model, "rotor.unbalances[2].mass_radius")  # the preset has two
    with pytest.raises(ParameterPathError, match="both set bearings"):
        set_parameters(model, ["bearings.inner.clearance", "bearings[0].inner.clearance"],
                       [1e-5, 2e-5])
    with pytest.raises(ValueError, match="must be > 0"):
        rj.sweep(model, {"bearings.inner.clearance": [1e-5, -1e-5]}, t_end=0.01)
    with pytest.raises(ValueError, match=r"model.gravity: values must be >= 0"):
        rj.sweep(model, {"model.gravity": [0.0, -9.81]}, t_end=0.01)
    check_values(model, ["model.gravity", "rotor.unbalances[0].phase"], [[0.0, -1.0]])


def test_set_parameters_under_jit_vmap_and_grad():
    model = passenger_car()
    paths = ["bearings.inner.clearance", "rotor.outer_diameters[3]", "model.gravity"]
    new = set_parameters(model, paths, [14e-6, 9e-3, 0.0])
    assert [float(b.inner.clearance) for b in new.bearings] == [14e-6, 14e-6]
    np.testing.assert_array_equal(np.asarray(new.rotor.shaft.outer_diameters)[2:5],
                                  [8e-3, 9e-3, 8e-3])
    assert float(new.gravity) == 0.0 and float(model.bearings[0].inner.clearance) == 13e-6

    def coefficient(c):  # k = mu R L^3 / (4 C^2) of the turbine-side inner film
        film = set_parameters(model, ["bearings.inner.clearance"], c[None]).bearings[1].inner
        return film.force_coefficient

    c = jnp.array([12e-6, 13e-6, 14e-6])
    k = jax.jit(jax.vmap(coefficient))(c)
    np.testing.assert_allclose(k, 6e-3 * 3.5e-3 * 4.5e-3**3 / (4 * c**2), rtol=1e-12)
    np.testing.assert_allclose(jax.vmap(jax.grad(coefficient))(c), -2 * k / c, rtol=1e-12)


def test_scale_parameters_scales_each_leaf_from_its_own_value_under_jit_and_grad():
    model = passenger_car()
    paths = ["rotor.outer_diameters", "bearings.ring_mass", "rotor.unbalances[1].mass_radius"]
    log_scale = jnp.log(jnp.array([1.1, 0.5, 3.0]))
    new = rj.scale_parameters(model, paths, log_scale)
    np.testing.assert_allclose(new.rotor.shaft.outer_diameters,
                               1.1 * np.asarray(model.rotor.shaft.outer_diameters), rtol=1e-14)
    for old, scaled in zip(model.bearings, new.bearings):
        assert float(scaled.ring_mass) == pytest.approx(0.5 * float(old.ring_mass), rel=1e-15)
        assert float(scaled.inner.clearance) == float(old.inner.clearance)  # not named
    unbalances = zip(model.rotor.unbalances, new.rotor.unbalances)
    assert [float(b.mass_radius) / float(a.mass_radius) for a, b in unbalances] == \
        pytest.approx([1.0, 3.0], rel=1e-14)

    def ring_mass(x):  # d/dx of m exp(x) is m exp(x)
        return rj.scale_parameters(model, ["bearings[0].ring_mass"], x[None]).bearings[0].ring_mass

    x = jnp.array([0.0, 0.2])
    np.testing.assert_allclose(jax.jit(jax.vmap(jax.grad(ring_mass)))(x),
                               float(model.bearings[0].ring_mass) * np.exp(x), rtol=1e-12)
    with pytest.raises(ValueError, match="log_scale"):
        rj.scale_parameters(model, paths, [0.0, 0.0])


def test_grid_is_the_product_and_points_are_rows():
    from rotorjax.io.sweeps import parameter_values

    paths, values = parameter_values({"a": [1, 2], "b": [10, 20, 30]})
    assert paths == ["a", "b"] and values.shape == (6, 2)
    np.testing.assert_array_equal(values[:3], [[1, 10], [1, 20], [1, 30]])
    _, points = parameter_values({"a": [1, 2], "b": [10, 20]}, grid=False)
    np.testing.assert_array_equal(points, [[1, 10], [2, 20]])
    with pytest.raises(ValueError, match="one length"):
        parameter_values({"a": [1, 2], "b": [10]}, grid=False)


# --- the batched run-ups ----------------------------------------------------------------


@pytest.mark.slow
def test_each_member_equals_the_single_run_up_of_its_model(model, swept):
    for i in (0, 2):  # the preset's values, and a larger inner clearance
        row = np.array([POINTS[p][i] for p in PATHS])
        single = _single(model, row)
        assert swept.status[i] == single.status == "ok"
        _assert_same_run(swept.member(i), single)
        assert swept.summary[i]["n_steps"] == single.attr("run_info")["num_steps"]
    # The larger clearance is a different run (the test can tell members apart).
    assert not np.allclose(swept.member(0)["journal_disp"].values,
                           swept.member(2)["journal_disp"].values, rtol=1e-3)


def test_a_member_in_contact_stops_alone_and_keeps_its_data(model, swept):
    assert swept.status == ["ok", "contact", "ok"]
    stopped = swept.member(1)
    t = stopped["time"].values
    assert 0.02 < t[-1] < T_END  # stopped in the second segment, data up to there kept
    assert "film contact" in swept.summary[1]["message"]
    assert swept.summary[1]["max_eccentricity_inner"] >= 0.97
    assert swept.member(0)["time"].values[-1] == pytest.approx(T_END)
    assert swept.member(2)["time"].values[-1] == pytest.approx(T_END)


@pytest.mark.slow
def test_on_the_cpu_members_run_in_turn_and_a_vmap_gives_the_same_members(model, swept,
                                                                          monkeypatch):
    """On a CPU device a batch's members are solved one after the other (each member's
    step loop one compiled kernel: rotorjax._runtime.configure_xla_loops), a stopped
    member's slot skipped; the vmapped batch (what a GPU runs) gives the same members,
    statuses and steps."""
    assert sweep_module.members_in_turn(jax.devices("cpu"))
    monkeypatch.setattr(sweep_module, "members_in_turn", lambda devices: False)
    vmapped = rj.sweep(model, POINTS, PROFILE, t_end=T_END, grid=False, settings=SETTINGS,
                       progress=False)
    assert vmapped.status == swept.status == ["ok", "contact", "ok"]
    for i in range(3):
        _assert_same_run(vmapped.member(i), swept.member(i))
        assert vmapped.summary[i]["n_steps"] == swept.summary[i]["n_steps"]


def test_dataset_has_a_member_axis_and_the_parameters_as_coordinates(swept):
    data = swept.data
    assert data.sizes["member"] == 3
    np.testing.assert_array_equal(data[PATHS[1]].values, POINTS[PATHS[1]])
    assert list(data["status"].values) == ["ok", "contact", "ok"]
    stop = swept.member(1)["time"].values[-1]
    after = data["time"].values > stop
    assert np.isnan(data["journal_disp"].values[1, after]).all()
    assert np.isfinite(data["journal_disp"].values[0]).all()
    table = swept.table()
    assert list(table["status"]) == ["ok", "contact", "ok"]
    assert {"sub1_onset_hz", "sub2_band_low_hz", "max_eccentricity_inner", *PATHS} <= \
        set(table.columns)
    stability = swept.stability
    assert stability["sub2"].dims == ("member", "speed_hz")


def test_a_killed_sweep_resumes_to_the_uninterrupted_result(model, swept, tmp_path,
                                                           monkeypatch):
    real = interrupt_at_second_segment(monkeypatch, sweep_module, "_batched_segment")
    kwargs = {"t_end": T_END, "grid": False, "settings": SETTINGS, "progress": False,
              "out": tmp_path}
    with pytest.raises(KeyboardInterrupt, match="sweep interrupted at t = 0.020000 s"):
        rj.sweep(model, POINTS, PROFILE, **kwargs)
    assert rj.RunUpResult.load(tmp_path / "members" / "member_00001.h5").status == \
        "interrupted"
    monkeypatch.setattr(sweep_module, "_batched_segment", real)
    with pytest.raises(rj.RunUpError, match="its values differ"):
        rj.sweep(model, {PATHS[0]: [1e-5, 3e-3, 3e-5], PATHS[1]: POINTS[PATHS[1]]},
                 PROFILE, resume=True, **kwargs)
    resumed = rj.sweep(model, POINTS, PROFILE, resume=True, **kwargs)
    assert resumed.status == swept.status
    for i in range(3):
        _assert_same_run(resumed.member(i), swept.member(i))
    loaded = rj.SweepResult.load(tmp_path)
    assert loaded.summary == resumed.summary
    np.testing.assert_array_equal(loaded.stability["sub1"].values,
                                  resumed.stability["sub1"].values)


def test_pin_steps_the_batch_on_one_core_after_its_compiling_first_segment(model, swept,
                                                                         monkeypatch):
    allowed = os.sched_getaffinity(0)
    seen = record_affinity(monkeypatch, sweep_module, "_batched_segment")
    pinned = rj.sweep(model, POINTS, PROFILE, t_end=T_END, grid=False, settings=SETTINGS,
                      progress=False, pin=True)
    assert len(seen) == 3 and seen[0] == allowed
    assert all(len(cores) == 1 and cores <= allowed for cores in seen[1:])
    assert os.sched_getaffinity(0) == allowed
    assert pinned.status == swept.status
    for i in range(3):
        _assert_same_run(pinned.member(i), swept.member(i))


# --- on a Dask cluster ------------------------------------------------------------------


def _kill_the_worker_of(client, batch, member_file, killed, timeout=240.0):
    """SIGKILL the worker process that runs task ``...-batch-<batch>`` once its member
    file exists (the batch is under way); ``killed`` gets that worker's address."""
    pids = client.run(os.getpid)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not member_file.exists():
        time.sleep(0.02)
    for address, keys in client.processing().items():
        if any(str(key).endswith(f"-batch-{batch}") for key in keys):
            killed.append(address)
            os.kill(pids[address], signal.SIGKILL)
            return


@pytest.mark.slow
def test_on_a_local_cluster_a_lost_worker_costs_only_its_batch(model, swept, tmp_path):
    """2 single-threaded worker processes, 2 batches of 3 members (the compiled solve of
    this module's sweep, and its t_end, so that the members' summaries are the programs
    the sweep compiled too: the workers find them all in the compile cache, none compiles
    anything). The worker of batch 1 is killed while it runs; Dask runs the batch again,
    the other worker is untouched."""
    import distributed  # a dependency of rotorjax: never skipped
    rows = [(3e-5, 50e-6), (3e-5, 56e-6), (2e-5, 50e-6)] * 2  # batch 1 repeats batch 0
    points = {PATHS[0]: [r[0] for r in rows], PATHS[1]: [r[1] for r in rows]}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        before, killed = client.run(os.getpid), []
        killer = threading.Thread(target=_kill_the_worker_of, args=(
            client, 1, tmp_path / "members" / "member_00003.h5", killed), daemon=True)
        killer.start()
        result = rj.sweep(model, points, PROFILE, t_end=T_END, grid=False, settings=SETTINGS,
                          out=tmp_path, batch_size=3, client=client, progress=False)
        killer.join(timeout=5)
        after = client.run(os.getpid)
    assert killed, "the batch finished before its worker could be killed"
    survivor = [a for a in before if a not in killed]
    assert after.get(survivor[0]) == before[survivor[0]]  # never restarted
    assert result.status == ["ok"] * 6
    for i in range(3):
        first, redone = result.member(i), result.member(i + 3)
        np.testing.assert_array_equal(first["journal_disp"].values,
                                      redone["journal_disp"].values)
    # The same members as this module's sweep (its values: the preset's, the larger
    # clearance), over the same whole run.
    for i, j in ((0, 0), (1, 2)):
        np.testing.assert_array_equal(result.member(i)["time"].values,
                                      swept.member(j)["time"].values)
        np.testing.assert_allclose(result.member(i)["journal_disp"].values,
                                   swept.member(j)["journal_disp"].values, rtol=1e-9,
                                   atol=1e-15)
    assert rj.SweepResult.load(tmp_path).status == ["ok"] * 6


def test_a_member_file_a_lost_worker_left_unreadable_starts_again(tmp_path):
    import h5py

    from rotorjax.io.sweeps import _member_recorder

    path = tmp_path / "member_00003.h5"
    path.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)  # torn in its first write
    recorder = _member_recorder(path)
    recorder.close()
    assert not path.exists() or h5py.is_hdf5(path)
    if path.exists():
        with h5py.File(path, "r"):
            pass  # a fresh, readable file


# --- several devices ------------------------------------------------------------------


@pytest.mark.slow
def test_a_batch_sharded_over_two_host_devices_equals_the_one_device_batch(tmp_path):
    """Each device runs its own share of the members (rotorjax.dynamics.sweep
    .map_over_devices), in a child process started with two XLA host devices: the
    members' steps and end states are those of the same batch on one device."""
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "two_devices.npz"
    child = Path(__file__).parent / "_two_device_sweep_child.py"
    done = subprocess.run([sys.executable, str(child), str(out)], timeout=600,
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    result = np.load(out)
    np.testing.assert_array_equal(result["both_steps"], result["one_steps"])
    assert np.all(result["both_steps"] > 50)
    np.testing.assert_allclose(result["both_states"], result["one_states"], rtol=1e-10,
                               atol=1e-12)
    assert not np.allclose(result["both_states"][0], result["both_states"][2])
