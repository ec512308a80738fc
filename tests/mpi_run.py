"""Run a Python program on several ranks under the MPICH wheel's mpirun and read back its
result: the program prints ``RESULT <json>`` on rank 0 (:func:`print_result`), the test
calls :func:`run_on_ranks` and gets the decoded dict."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

MPIRUN = Path(sys.executable).parent / "mpirun"
PREFIX = "RESULT "

needs_mpirun = pytest.mark.skipif(not MPIRUN.exists(), reason="mpirun of the MPICH wheel not found")


def run_on_ranks(argv, ranks=2, timeout=600, cwd=None):
    """Run ``python *argv`` on ``ranks`` ranks (one numba thread each); assert it exits
    with 0 and return the JSON of the last ``RESULT`` line of its stdout."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    out = subprocess.run([str(MPIRUN), "-n", str(ranks), sys.executable, *map(str, argv)],
                         capture_output=True, text=True, timeout=timeout, env=env, cwd=cwd)
    assert out.returncode == 0, out.stderr[-3000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith(PREFIX)][-1]
    return json.loads(line[len(PREFIX):])


def print_result(summary):
    """Print ``summary`` as the ``RESULT`` line that :func:`run_on_ranks` reads (call on rank 0)."""
    print(PREFIX + json.dumps(summary), flush=True)
