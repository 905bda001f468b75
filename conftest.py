"""Repository-wide pytest set-up for the sNNPB course kit (see pytest.ini).

- Figures drawn by the tests themselves use matplotlib's non-interactive Agg backend. Only this
  process is switched (matplotlib.use, not the MPLBACKEND variable): the notebook kernels that
  `pytest --nbval` starts keep the inline backend, so their figures match the stored PNG outputs.
- Those kernels run with the notebook's folder (book/) as working directory; putting the
  repository root on PYTHONPATH lets them `import snnpb` as the tests do.
- The sanitize file named in pytest.ini is relative to the repository root; resolve it there so
  that `pytest --nbval` also works when started from a subfolder.
- Every test starts from the same global random state (Python's, numpy's and torch's), whatever
  ran before it: a test that draws unseeded numbers sees the same numbers alone, in the whole
  suite, or in any selection of it.
"""

import os
import random
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent

try:
    import matplotlib
except ImportError:  # the tests that draw need matplotlib; the rest do not
    pass
else:
    matplotlib.use("Agg")

# The training engine caches its speed calibration per machine (snnpb/engines/blocked.py); the tests and the
# notebook kernels they start use a cache of their own, not the user's ~/.cache/snnpb.
if "SNNPB_CACHE_DIR" not in os.environ:
    import tempfile

    os.environ["SNNPB_CACHE_DIR"] = tempfile.mkdtemp(prefix="snnpb-test-cache-")

os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
)


def pytest_configure(config):
    sanitize = getattr(config.option, "nbval_sanitize_with", None)
    if sanitize and not Path(sanitize).is_absolute() and not Path(sanitize).exists():
        config.option.nbval_sanitize_with = str(ROOT / sanitize)


@pytest.fixture(autouse=True)
def _same_random_state_for_every_test():
    random.seed(0)
    try:
        import numpy as np
        import torch
    except ImportError:
        return
    np.random.seed(0)
    torch.manual_seed(0)
