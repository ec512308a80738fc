"""The results folder of a ``soilbag run``: exclusive use, no mixing with another run,
and the console output saved in it (no MPI here: rank 0 calls this).

* `prepare` creates the folder, takes its lock (``.soilbag.lock``, an advisory
  ``flock`` held while the returned `Lock` lives; a second run into the folder fails at
  once) and, for a new run, requires the folder to be empty. A folder holding an earlier
  run is cleared only if ``replace`` is asked for; a non-empty folder that does not look
  like a results folder (none of RUN_FILES) is never cleared.
* `ConsoleLog` copies everything written to stdout and stderr into ``console.log``.
* `write_units` writes the unit of each column of a CSV file into a sidecar file.
"""

from __future__ import annotations

import csv
import fcntl
import os
import shutil
import sys
import traceback
from pathlib import Path

LOCK = ".soilbag.lock"
CONSOLE_LOG = "console.log"
#: Files of which any one marks a folder as the results folder of a run.
RUN_FILES = ("scene.toml", "history.csv", "checkpoint.npz", "summary.txt", "versions.txt")


class FolderError(ValueError):
    """The results folder cannot be used (in use, holds files, cannot be written)."""


class Lock:
    """An exclusive advisory lock on DIR/LOCK, taken on construction (FolderError if
    another process holds it); the file keeps the pid of the holder."""

    def __init__(self, directory: Path):
        path = Path(directory) / LOCK
        try:
            self._file = path.open("a+")
        except OSError as err:
            raise FolderError(f"cannot write into the results folder {directory} "
                              f"({err.strerror})") from None
        try:
            fcntl.flock(self._file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.seek(0)
            pid = self._file.read().strip() or "unknown"
            self._file.close()
            raise FolderError(f"{directory} is in use by another run (pid {pid})") from None
        self._file.seek(0)
        self._file.truncate()
        self._file.write(f"{os.getpid()}\n")
        self._file.flush()

    def release(self) -> None:
        if not self._file.closed:
            fcntl.flock(self._file, fcntl.LOCK_UN)
            self._file.close()


def prepare(directory, replace: bool = False, restart: bool = False) -> Lock:
    """Create ``directory`` (with its parents), lock it and, unless ``restart``, make sure
    it holds no other run: empty, or cleared first if ``replace`` and it is a results
    folder. Returns the `Lock` (release it when the run ends); FolderError otherwise."""
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FolderError(f"cannot create the results folder {directory} "
                          f"({err.strerror})") from None
    lock = Lock(directory)
    if restart:
        return lock
    content = [p for p in directory.iterdir() if p.name != LOCK]
    if not content:
        return lock
    if not any((directory / name).exists() for name in RUN_FILES):
        lock.release()
        raise FolderError(f"{directory} is not empty and holds no soilbag run; choose "
                          "another --out")
    if not replace:
        lock.release()
        raise FolderError(f"{directory} holds another run; --replace clears it, --restart "
                          "continues it, or choose another --out")
    try:
        for path in content:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
    except OSError as err:
        lock.release()
        raise FolderError(f"cannot clear {directory} ({err.strerror}: {err.filename})") \
            from None
    return lock


class _Tee:
    def __init__(self, stream, log):
        self.stream, self.log = stream, log

    def write(self, text):
        self.log.write(text)
        return self.stream.write(text)

    def flush(self):
        self.log.flush()
        self.stream.flush()

    def __getattr__(self, name):
        return getattr(self.stream, name)


class ConsoleLog:
    """Context manager: stdout and stderr are also written to ``path`` (appended to if
    ``append``), line by line, so that the file follows a long run as it goes.
    `traceback` writes the current exception's traceback to the file only."""

    def __init__(self, path, append: bool = False):
        self.path = Path(path)
        self.append = append

    def __enter__(self):
        self._log = self.path.open("a" if self.append else "w", buffering=1)
        self._old = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = _Tee(sys.stdout, self._log), _Tee(sys.stderr, self._log)
        return self

    def traceback(self) -> None:
        traceback.print_exc(file=self._log)
        self._log.flush()

    def __exit__(self, *exc):
        sys.stdout.flush()
        sys.stderr.flush()
        sys.stdout, sys.stderr = self._old
        self._log.close()
        return False


def write_units(csv_path, units: dict[str, tuple[str, str]]) -> Path:
    """Write ``<csv stem>.units.csv`` beside ``csv_path``: one row (column, unit, meaning)
    per entry of ``units`` (column -> (unit, meaning); unit "1" = dimensionless)."""
    csv_path = Path(csv_path)
    path = csv_path.with_name(csv_path.stem + ".units.csv")
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["column", "unit", "meaning"])
        w.writerows([col, unit, meaning] for col, (unit, meaning) in units.items())
    return path
