"""Build pressure_gauge.fmu: a supplier's depth gauge as an FMI 3.0 C FMU (bar)."""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from fmus_src.common.c_fmu import main  # noqa: E402

if __name__ == "__main__":
    main(
        HERE,
        "pressure_gauge",
        [HERE / "pressure_gauge.c", HERE.parent / "common" / "fmi3_stubs.c"],
        fmi_major=3,
    )
