import numpy as np
import pytest

import rotorjax  # noqa: F401
from rotorjax.io.results import CHANNEL_DIMS, ResultWriter, RunUpResult, read_checkpoint


def _channels(n, n_probe=1, rng=None):
    rng = np.random.default_rng(0) if rng is None else rng
    sizes = {"probe": n_probe, "bearing": 2, "axis": 2, "housing_probe": 0, "direction": 3}
    return {name: rng.normal(size=(n, *(sizes[d] for d in dims)))
            for name, dims in CHANNEL_DIMS.items()}


def _write(path, segments):
    writer = ResultWriter(path, probes=["nose"], bearings=["compressor", "turbine"],
                          clearance_inner=[12e-6, 12e-6], clearance_outer=[30e-6, 30e-6],
                          attrs={"model": {"a": [1.0, 2.0]}, "coupling": "rigid"})
    t0 = 0.0
    for k, ch in enumerate(segments):
        n = len(ch["speed_hz"])
        t = t0 + np.arange(1, n + 1) * 1e-3
        writer.append(t, ch, {"segment": k, "state": np.full(3, k)})
        t0 = t[-1]
    writer.finish("ok")
    return writer


def test_segments_append_and_load_as_labelled_dataset(tmp_path):
    segs = [_channels(5), _channels(7, rng=np.random.default_rng(1))]
    path = tmp_path / "run.h5"
    _write(path, segs)
    res = RunUpResult.load(path)
    assert res.status == "ok"
    assert res.data.sizes["time"] == 12
    assert list(res.data["bearing"].values) == ["compressor", "turbine"]
    np.testing.assert_array_equal(res["journal_disp"].values[5:], segs[1]["journal_disp"])
    assert res["probe_disp"].dims == ("time", "probe", "axis")
    assert res.attr("model") == {"a": [1.0, 2.0]}
    assert int(read_checkpoint(path)["segment"]) == 1


def test_housing_probe_channel_round_trip_and_old_files_without_it(tmp_path):
    import h5py

    path = tmp_path / "coupled.h5"
    channels = _channels(4)
    channels["housing_probe_disp"] = np.random.default_rng(2).normal(size=(4, 2, 3))
    writer = ResultWriter(path, probes=["nose"], bearings=["compressor", "turbine"],
                          clearance_inner=[12e-6, 12e-6], clearance_outer=[30e-6, 30e-6],
                          attrs={"coupling": "coupled"}, housing_probes=["c_top", "t_top"])
    writer.append(np.arange(4) * 1e-3, channels, {"state": np.zeros(2)})
    writer.finish("ok")
    loaded = RunUpResult.load(path)
    assert list(loaded["housing_probe"].values) == ["c_top", "t_top"]
    assert loaded["housing_probe_disp"].dims == ("time", "housing_probe", "direction")
    np.testing.assert_array_equal(loaded["housing_probe_disp"].values,
                                  channels["housing_probe_disp"])
    loaded.save(tmp_path / "copy.h5")
    np.testing.assert_array_equal(RunUpResult.load(tmp_path / "copy.h5")["housing_probe_disp"],
                                  channels["housing_probe_disp"])
    # A file written before the channel existed loads with no housing probes.
    with h5py.File(path, "a") as f:
        del f["samples/housing_probe_disp"]
        del f.attrs["housing_probes"]
    old = RunUpResult.load(path)
    assert old["housing_probe_disp"].shape == (4, 0, 3)


def test_save_load_round_trip_is_exact(tmp_path):
    path = tmp_path / "a.h5"
    _write(path, [_channels(4)])
    first = RunUpResult.load(path)
    first.save(tmp_path / "b.h5")
    second = RunUpResult.load(tmp_path / "b.h5")
    for name in CHANNEL_DIMS:
        np.testing.assert_array_equal(first[name].values, second[name].values)
    assert second.status == "ok"
    assert second.attr("coupling") == "rigid"


def test_missing_channel_is_an_error_not_a_half_written_file(tmp_path):
    path = tmp_path / "run.h5"
    writer = ResultWriter(path, probes=["nose"], bearings=["compressor", "turbine"],
                          clearance_inner=[1e-5, 1e-5], clearance_outer=[3e-5, 3e-5], attrs={})
    bad = _channels(3)
    del bad["shell_force"]
    with pytest.raises(KeyError, match="shell_force"):
        writer.append(np.arange(3.0), bad, {"segment": 0})
    with pytest.raises(ValueError, match="lengths"):
        writer.append(np.arange(4.0), _channels(3), {"segment": 0})
    assert RunUpResult.load(path).data.sizes["time"] == 0


def test_a_resumed_run_is_running_again_once_it_commits(tmp_path):
    """Ctrl-C leaves "interrupted"; the resume's first committed segment makes the file
    (and the in-memory recorder) "running" again, so that a resume killed later is
    recorded as running (in progress, or killed), not as interrupted; its end is "ok"."""
    from rotorjax.dynamics.recorder import MemoryRecorder, RunMeta
    from rotorjax.io.results import HDF5Recorder, read_attrs

    meta = RunMeta(attrs={"model": {}, "coupling": "rigid"}, probes=("nose",),
                   bearings=("compressor", "turbine"), clearance_inner=(12e-6, 12e-6),
                   clearance_outer=(30e-6, 30e-6))
    path = tmp_path / "run.h5"
    segment = _channels(4)
    times = [np.arange(1, 5) * 1e-3, np.arange(5, 9) * 1e-3]
    first = HDF5Recorder(path)
    memory = MemoryRecorder()
    for recorder in (first, memory):
        assert recorder.start(meta) is None
        recorder.append(times[0], segment, {"segment": 0, "state": np.zeros(3)})
        recorder.finish("interrupted", {})
    first.close()
    resumed = HDF5Recorder(path, resume=True)
    for recorder, status in ((resumed, lambda: read_attrs(path)["status"]),
                             (memory, lambda: memory.status)):
        stored = recorder.start(meta)
        assert stored.status == "interrupted" == status()
        recorder.append(times[1], segment, {"segment": 1, "state": np.ones(3)})
        assert status() == "running"
        recorder.finish("ok", {})
        assert status() == "ok"
    resumed.close()
    assert RunUpResult.load(path).data.sizes["time"] == 8
