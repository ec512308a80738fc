"""Watchdog process of an MPI rank started by the ``soilbag run --np`` launcher.

Run as a script (``python -S launcher_watchdog.py LAUNCHER RANK GRACE POLL``; it imports
nothing of the package, so it starts in a few tens of ms): polls every POLL s; once the
launcher LAUNCHER is gone it sends SIGTERM to the rank RANK (the graceful stop: the run
ends after the current increment, with its checkpoint) and SIGKILL GRACE s later if the
rank is still there. It exits as soon as the rank is gone.

It is a process and not a thread of the rank because a thread needs the GIL to act, and a
rank can hold the GIL for long inside a compiled call (a factorization, a blocking
collective whose partner is gone); a killed launcher must not leave ranks behind.

It runs in a session of its own (`cli._watch_launcher`) and ignores SIGTERM, SIGINT and
SIGHUP: an MPI launcher that is told to stop passes the signal on to its ranks and their
process groups, and a watchdog stopped with them is no backstop for a rank whose graceful
stop then hangs (a second SIGTERM stops a rank at once, wherever it is, and its partner
waits in a collective for ever). The killed-launcher test of the CLI failed so in two full
CI runs, mpirun and both ranks still there 30 s after the launcher, while the watchdog was
in the rank's process group and had the default handlers.
"""

import os
import signal
import sys
import time


def alive(pid: int) -> bool:
    """Whether a process ``pid`` exists (a zombie counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:   # no /proc (not Linux): kill(pid, 0) is all we know
        return True


def send(pid: int, signum: int) -> None:
    """Signal ``pid``; nothing if it has just gone."""
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass


def watch(launcher: int, rank: int, grace: float, poll: float) -> int:
    """Wait for the launcher or the rank to go; stop the rank in the first case."""
    while alive(rank):
        if not alive(launcher):
            send(rank, signal.SIGTERM)
            deadline = time.monotonic() + grace
            while alive(rank) and time.monotonic() < deadline:
                time.sleep(poll)
            if alive(rank):
                send(rank, signal.SIGKILL)
            return 0
        time.sleep(poll)
    return 0


if __name__ == "__main__":
    for signum in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)
    launcher_pid, rank_pid, grace_s, poll_s = sys.argv[1:5]
    sys.exit(watch(int(launcher_pid), int(rank_pid), float(grace_s), float(poll_s)))
