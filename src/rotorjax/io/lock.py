"""An exclusive lock on an output location, so that two runs never write into one place.

``OutputLock(path)`` takes ``fcntl.flock`` on ``path`` (created if missing) and writes
the holder's process id into it; a second taker gets :class:`LockedError` naming that
process. The kernel drops the lock when the holder exits, also after ``kill -9``, so a
stale lock file never blocks a later run.
"""

import fcntl
import os
from pathlib import Path


class LockedError(RuntimeError):
    """The output is locked by another process."""


class OutputLock:
    def __init__(self, path, what=None):
        self.path = Path(path)
        self.what = what if what is not None else str(self.path)
        self._fd = None

    def acquire(self) -> "OutputLock":
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            os.close(fd)
            raise LockedError(f"{self.what} is in use by another run (process {holder}, "
                              f"lock {self.path}); wait for it to end or choose another "
                              "output") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is not None:
            os.ftruncate(self._fd, 0)
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
