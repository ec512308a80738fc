"""The git commit a benchmark ran on (for its run_info record)."""

from __future__ import annotations

import subprocess
from pathlib import Path


def git_head() -> str:
    """Short HEAD commit of the repository, or "unknown" outside a checkout."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, cwd=Path(__file__).parent, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
