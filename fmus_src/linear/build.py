"""Build linear.fmu: compile linear.c with the system C compiler and zip it."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from fmus_src.common.c_fmu import main  # noqa: E402

if __name__ == "__main__":
    main(HERE, "linear", [HERE / "linear.c"])
