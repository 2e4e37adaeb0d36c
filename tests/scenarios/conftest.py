"""Put this folder on sys.path so the tests share ``channel_check`` under any pytest import
mode (importlib mode does not add it)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
