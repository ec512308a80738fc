"""A load program: the path of the top platen as a sequence of stages.

A stage names targets of the top platen's two degrees of freedom (the bottom platen is
fixed, the top one moves parallel to itself, without rotation):

* ``u2`` (m): the vertical displacement (downwards positive) is driven to this value;
* ``u1`` (m): the horizontal displacement is driven to this value;
* ``F_v`` (N/m): alone, the platen moves down under displacement control until the
  vertical force reaches F_v (the crossing increment is shortened until it lands within
  ``FORCE_TOLERANCE``); with ``u1``, F_v is held by force control while u1 moves (the
  platen's vertical position is then an unknown of the Newton system).

Each stage is driven by one load parameter lambda (m of platen travel). A displacement
stage travels ``max(|du1|, |du2|)`` and moves u1 and u2 linearly in lambda; a held-force
stage travels ``|du1|``; a compress-to-force stage travels down by at most
``u2_max - u2``. The stages follow one another on a continuous lambda, so a restart
continues wherever it stopped (`Segment` records where a stage started).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: relative tolerance on F_v at the end of a compress-to-force stage
FORCE_TOLERANCE = 1.0e-3


@dataclass(frozen=True)
class Stage:
    """One stage of the top platen's path (see module docstring); ``du_first`` and
    ``du_max`` (m of travel) override the run's step control in this stage."""

    u2: float | None = None
    u1: float | None = None
    F_v: float | None = None
    du_first: float | None = None
    du_max: float | None = None

    def __post_init__(self):
        for name in ("u2", "u1", "F_v", "du_first", "du_max"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                raise ValueError(f"stage {name} must be finite, got {value!r}")
        if self.u2 is None and self.u1 is None and self.F_v is None:
            raise ValueError("a stage needs a target: u2, u1 or F_v")
        if self.u2 is not None and self.F_v is not None:
            raise ValueError("a stage prescribes either u2 or F_v, not both")
        if self.F_v is not None and not self.F_v > 0:
            raise ValueError(f"stage F_v must be > 0 (N/m, compression), got {self.F_v!r}")
        for name in ("du_first", "du_max"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"stage {name} must be > 0 (m), got {value!r}")

    @property
    def kind(self) -> str:
        """"displacement", "compress_to_force" or "hold_force"."""
        if self.F_v is None:
            return "displacement"
        return "compress_to_force" if self.u1 is None else "hold_force"


@dataclass(frozen=True)
class Segment:
    """A stage placed on the load parameter: it starts at ``lam_start`` with the platen
    at (``u1_start``, ``u2_start``) and ends at ``lam_end`` (or earlier, at its force);
    ``rate_u1``, ``rate_u2``: platen displacement per unit lambda (rate_u2 is 0 while the
    force is held, the vertical position being an unknown)."""

    index: int
    stage: Stage
    lam_start: float
    lam_end: float
    u1_start: float
    u2_start: float
    rate_u1: float
    rate_u2: float

    @property
    def force_held(self) -> bool:
        return self.stage.kind == "hold_force"

    def u1_at(self, lam: float) -> float:
        return self.u1_start + (lam - self.lam_start) * self.rate_u1

    def u2_at(self, lam: float) -> float:
        """Prescribed u2 (m) at lam; while the force is held, the stage's start value
        (the actual position is the unknown)."""
        return self.u2_start + (lam - self.lam_start) * self.rate_u2

    def crosses_u2(self, u2: float) -> float | None:
        """The lam strictly inside the segment at which the prescribed platen passes u2
        (m) while compressing, or None (no vertical motion, force held, or u2 outside)."""
        if self.force_held or not self.rate_u2 > 0.0:
            return None
        lam = self.lam_start + (u2 - self.u2_start) / self.rate_u2
        return lam if self.lam_start < lam < self.lam_end else None


class LoadProgram:
    """The stages of a run. ``u2_max`` (m): the deepest a compress-to-force stage may
    go before the run stops for not reaching its force."""

    def __init__(self, stages, u2_max: float):
        self.stages = tuple(stages)
        if not self.stages:
            raise ValueError("a load program needs at least one stage")
        self.u2_max = u2_max

    @classmethod
    def compression(cls, u2_end: float) -> "LoadProgram":
        """The one-stage program of a vertical compression to u2_end (m)."""
        return cls([Stage(u2=u2_end)], u2_end)

    def segment(self, index: int, lam_start: float, u1_start: float,
                u2_start: float) -> Segment:
        """Stage ``index`` placed at lam_start with the platen at (u1_start, u2_start)."""
        st = self.stages[index]
        du1 = 0.0 if st.u1 is None else st.u1 - u1_start
        if st.kind == "displacement":
            du2 = 0.0 if st.u2 is None else st.u2 - u2_start
            travel = max(abs(du1), abs(du2))
        elif st.kind == "compress_to_force":
            du2 = self.u2_max - u2_start
            travel = du2
        else:
            du2 = 0.0
            travel = abs(du1)
        if not travel > 0:
            raise ValueError(f"stage {index + 1} moves nothing: the platen is at u1 = "
                             f"{u1_start!r}, u2 = {u2_start!r} m already"
                             + (f" (beyond u2_max = {self.u2_max!r} m)"
                                if st.kind == "compress_to_force" else ""))
        return Segment(index, st, lam_start, lam_start + travel, u1_start, u2_start,
                       du1 / travel, du2 / travel)
