"""Build usbl.fmu in C: components.sensors.Usbl in usbl.c on the generic FMI layer
(fmus_src/common/c_model.py), its draws from cosim's shared generator when the model draws
(a ping: the dropout, the fix's two errors), with the contract of the Python FMU in usbl.py,
its reference twin (``--python`` builds that one instead): the same variables, and the same
numbers from the same seed (tests/fmus/test_c_fmus.py).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from fmus_src.common import c_model  # noqa: E402
from fmus_src.usbl.usbl import UsblFmu  # noqa: E402


def build(out_dir: Path) -> Path:
    """Compile usbl.c on the FMI layer; pack ``usbl.fmu`` into ``out_dir``."""
    core = c_model.core_of(
        "usbl", UsblFmu, "The support ship's acoustic position fixes, one round trip late (C)"
    )
    return c_model.build(core, HERE / "usbl.c", out_dir)


if __name__ == "__main__":
    c_model.main(build, __file__)
