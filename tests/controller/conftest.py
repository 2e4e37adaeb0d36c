"""The controller tests share independent references (``mrpi_reference``): put this folder on
sys.path so they import under any pytest import mode (importlib mode does not add it)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
