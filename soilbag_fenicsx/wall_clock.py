"""Where the wall time of a run goes: seconds of its named parts (the fields and history
written during the run, the checkpoints and band measurements after each increment, the
figures at the end), for the run's summary.txt and key_results.json."""

from __future__ import annotations

import time
from contextlib import contextmanager


class WallClock:
    """Accumulated wall seconds per part name, in the order the parts first ran."""

    def __init__(self):
        self.seconds: dict[str, float] = {}

    @contextmanager
    def part(self, name: str):
        """Add the wall time of the ``with`` block to ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t0
