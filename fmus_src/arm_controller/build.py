"""Build arm_controller.fmu in C: components.arm_control (IK, quintic, eq. 4) in
arm_controller.c on the generic FMI layer (fmus_src/common/c_model.py), with the contract of
the Python FMU in arm_controller.py, its reference twin (``--python`` builds that one instead):
the same variables, and the same numbers (tests/fmus/test_c_fmus.py).
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from fmus_src.arm_controller.arm_controller import ArmControllerFmu  # noqa: E402
from fmus_src.common import c_model  # noqa: E402


def build(out_dir: Path) -> Path:
    """Compile arm_controller.c on the FMI layer; pack ``arm_controller.fmu`` into ``out_dir``."""
    core = c_model.core_of(
        "arm_controller",
        ArmControllerFmu,
        "IK (eqs. 1-3), quintic trajectory and acceleration feed-forward (eq. 4) (C)",
    )
    return c_model.build(core, HERE / "arm_controller.c", out_dir)


if __name__ == "__main__":
    c_model.main(build, __file__)
