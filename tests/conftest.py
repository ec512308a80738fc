import sys
from pathlib import Path

import soilbag_fenicsx  # noqa: F401  (loads MPI via dolfinx_solver before any dolfinx import)

# the independent reference implementation lives next to the tests
sys.path.insert(0, str(Path(__file__).parent))
