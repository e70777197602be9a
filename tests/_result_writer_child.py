"""Child process of the result-file fault tests (tests/test_result_faults.py).

``python _result_writer_child.py PATH MODE [ARG]`` writes segments ``segment(k)`` into a
fresh result file: MODE ``kill-in-write K`` kills itself with SIGKILL inside the append
of segment K (samples written, commit marker not); ``forever`` appends until killed;
``file-size LIMIT`` limits the file size (RLIMIT_FSIZE, a full disk) and reports the
write error.
"""

import os
import resource
import signal
import sys

import numpy as np

from rotorjax.io.results import ResultWriteError, ResultWriter

N_PER_SEGMENT = 50


def segment(k):
    """The deterministic samples and checkpoint of segment ``k``."""
    from rotorjax.dynamics.recorder import CHANNEL_DIMS

    rng = np.random.default_rng(k)
    sizes = {"probe": 1, "bearing": 2, "axis": 2, "housing_probe": 0, "direction": 3}
    channels = {name: rng.normal(size=(N_PER_SEGMENT, *(sizes[d] for d in dims)))
                for name, dims in CHANNEL_DIMS.items()}
    time = (k + np.arange(1, N_PER_SEGMENT + 1) / N_PER_SEGMENT) * 1e-2
    return time, channels, {"segment": k, "state": np.full(4, float(k)), "num_steps": k,
                            "num_rejected": 0}


def new_writer(path, cls=ResultWriter):
    return cls(path, probes=["nose"], bearings=["compressor", "turbine"],
               clearance_inner=[12e-6, 12e-6], clearance_outer=[30e-6, 30e-6],
               attrs={"model": {"a": 1.0}})


class KilledInWrite(ResultWriter):
    kill_at = None

    def _commit(self, n_samples, number):
        if number == self.kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        super()._commit(n_samples, number)


def main(path, mode, arg=None):
    if mode == "kill-in-write":
        KilledInWrite.kill_at = int(arg)
        writer = new_writer(path, KilledInWrite)
        for k in range(100):
            writer.append(*segment(k))
    elif mode == "forever":
        writer = new_writer(path)
        print("ready", flush=True)
        for k in range(100_000):
            writer.append(*segment(k))
    elif mode == "file-size":
        writer = new_writer(path)
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # then write() fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (int(arg), int(arg)))
        try:
            for k in range(100_000):
                writer.append(*segment(k))
        except ResultWriteError as error:
            print(f"ResultWriteError after {k} segments: {error}", flush=True)
            sys.exit(1)


if __name__ == "__main__":
    main(*sys.argv[1:])
