"""Build this folder's FMU with the export helper (python fmus_src/<name>/build.py --out DIR)."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from fmus_src.common.python_fmu import main

if __name__ == "__main__":
    main(__file__)
