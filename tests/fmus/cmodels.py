"""Test FMUs in C on cosim's cfmu skeleton: model exchange and co-simulation, FMI 2.0 and 3.0.

Each model is a C file in ``tests/fmus/c/models`` and an interface here (a
:class:`CModel`); :func:`build` compiles one into an FMU with the chosen FMI version and
interfaces (``me=True, cs=False`` gives a model-exchange-only FMU, as OpenModelica
exports by default).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import fmpy

from fmus_src.common.c_fmu import compile_shared, pack
from fmus_src.common.cfmu.describe import CModel, CVar, defines, model_description

REPO = Path(__file__).resolve().parents[2]
MODELS = REPO / "tests/fmus/c/models"
SKELETON = REPO / "fmus_src/common/cfmu"


def _der(state: str) -> CVar:
    return CVar(f"der({state})", causality="local", derivative_of=state)


def spec(name: str) -> CModel:
    """Return the interface of test model ``name``."""
    if name == "bouncing_ball":
        return CModel(
            name,
            [
                CVar("h", causality="output", initial="exact", start=1.0, unit="m", description="height"),
                _der("h"),
                CVar("v", causality="output", initial="exact", start=0.0, unit="m/s", description="speed"),
                _der("v"),
                CVar("g", causality="parameter", variability="fixed", start=-9.81, unit="m/s2"),
                CVar("e", causality="parameter", variability="tunable", start=0.7),
                CVar("v_min", variability="constant", start=0.1, unit="m/s"),
                CVar("z", description="event indicator: the height", indicator=True),
            ],
            stop_time=3.0,
            step_size=0.01,
        )
    if name == "dahlquist":
        return CModel(
            name,
            [
                CVar("x", causality="output", initial="exact", start=1.0),
                _der("x"),
                CVar("k", causality="parameter", variability="fixed", start=1.0),
            ],
            stop_time=10.0,
            step_size=0.1,
        )
    if name == "vanderpol":
        return CModel(
            name,
            [
                CVar("x0", causality="output", initial="exact", start=2.0),
                _der("x0"),
                CVar("x1", causality="output", initial="exact", start=0.0),
                _der("x1"),
                CVar("mu", causality="parameter", variability="fixed", start=1.0),
            ],
            stop_time=20.0,
            step_size=0.1,
        )
    if name == "stair":
        return CModel(
            name,
            [
                CVar(
                    "counter", "Integer", causality="output", variability="discrete", initial="exact", start=1
                ),
            ],
            stop_time=10.0,
            step_size=0.2,
        )
    if name == "resource":
        return CModel(
            name,
            [CVar("y", "Integer", causality="output", variability="discrete", description="resources/y.txt")],
            stop_time=1.0,
            step_size=0.1,
        )
    if name == "feedthrough":
        return CModel(
            name,
            [
                CVar("u", causality="input", start=0.0),
                CVar("y", causality="output", depends_on=("u",)),
                CVar("x", causality="output", initial="exact", start=0.0, description="integral of u"),
                _der("x"),
                CVar("k", "Integer", causality="input", variability="discrete", start=0),
                CVar("ky", "Integer", causality="output", variability="discrete", depends_on=("k",)),
                CVar("b", "Boolean", causality="input", variability="discrete", start=False),
                CVar("by", "Boolean", causality="output", variability="discrete", depends_on=("b",)),
            ],
            stop_time=2.0,
            step_size=0.1,
        )
    if name == "terminator":
        return CModel(
            name,
            [
                CVar("x", causality="output", initial="exact", start=0.0),
                _der("x"),
                CVar("t_end", causality="parameter", variability="fixed", start=0.5),
            ],
            stop_time=2.0,
            step_size=0.1,
        )
    if name == "bracket":
        return CModel(
            name,
            [
                CVar("u[1]", causality="input", start=0.0),
                CVar("u[2]", causality="input", start=0.0),
                CVar("outputs[1]", causality="output", depends_on=("u[1]",)),
                CVar("outputs[2]", causality="output", depends_on=("u[2]",)),
                CVar("outputs1", causality="output", depends_on=(), description="not outputs[1]"),
            ],
            me=False,
            stop_time=1.0,
            step_size=0.1,
        )
    if name == "faulty":
        return CModel(
            name,
            [
                CVar("u", causality="input", start=0.0),
                CVar("y", causality="output", depends_on=("u",), description="u + 1"),
                CVar("fault_time", causality="parameter", variability="fixed", start=1.0, unit="s"),
                CVar(
                    "mode",
                    "Integer",
                    causality="parameter",
                    variability="fixed",
                    start=0,
                    description="0 none, 1 Error, 2 NaN, 3 segfault, 4 abort, 5 exit(0), 6 hang",
                ),
            ],
            me=False,
            stop_time=2.0,
            step_size=0.1,
        )
    if name == "gain3":
        return CModel(
            name,
            [
                CVar("u", causality="input", start=(0.0, 0.0), size=2),
                CVar("A", causality="parameter", variability="fixed", start=(1.0, 2.0, 3.0, 4.0), size=4),
                CVar("y", causality="output", size=2, depends_on=("u",)),
                CVar("total", causality="output", depends_on=("u",)),
            ],
            me=False,
            stop_time=1.0,
            step_size=0.1,
        )
    if name == "gain":
        return CModel(
            name,
            [
                CVar("u", causality="input", start=0.0),
                CVar("y", causality="output", depends_on=("u",), description="k u + n u^3 + b + c sin(w t)"),
                CVar("k", causality="parameter", variability="tunable", start=0.5),
                CVar("n", causality="parameter", variability="tunable", start=0.0),
                CVar("b", causality="parameter", variability="tunable", start=1.0),
                CVar("c", causality="parameter", variability="tunable", start=0.0),
                CVar("w", causality="parameter", variability="tunable", start=1.0, unit="rad/s"),
                CVar(
                    "late", "Integer", causality="parameter", variability="fixed", start=0,
                    description="1: no output before the first step",
                ),
            ],
            me=False,
            stop_time=2.0,
            step_size=0.1,
        )
    if name == "loop808_a":
        return CModel(
            name,
            [
                CVar("c", causality="input", start=0.0),
                CVar("a", causality="output", depends_on=("c",)),
                CVar("b", causality="output", depends_on=("c",)),
            ],
            me=False,
            stop_time=1.0,
            step_size=0.1,
        )
    if name == "loop808_b":
        return CModel(
            name,
            [
                CVar("a", causality="input", start=0.0),
                CVar("b", causality="input", start=0.0),
                CVar("c", causality="output", depends_on=("a", "b"), start=1.0, initial="approx"),
            ],
            me=False,
            stop_time=1.0,
            step_size=0.1,
        )
    if name == "oscillator_s1":
        return CModel(
            name,
            [
                CVar("x2", causality="input", start=0.0, unit="m"),
                CVar("v2", causality="input", start=0.0, unit="m/s"),
                CVar("F", causality="output", unit="N", depends_on=("x2", "v2"), description="on mass 2"),
                CVar("x1", causality="output", initial="exact", start=1.0, unit="m"),
                _der("x1"),
                CVar("v1", causality="output", initial="exact", start=0.0, unit="m/s"),
                _der("v1"),
                CVar("m1", causality="parameter", variability="fixed", start=1.0, unit="kg"),
                CVar("c1", causality="parameter", variability="fixed", start=4 * math.pi**2, unit="N/m"),
                CVar("d1", causality="parameter", variability="fixed", start=0.0, unit="N.s/m"),
                CVar("cc", causality="parameter", variability="fixed", start=16 * math.pi**2, unit="N/m"),
                CVar("dc", causality="parameter", variability="fixed", start=0.0, unit="N.s/m"),
            ],
            me=False,
            stop_time=2.0,
            step_size=1e-3,
        )
    if name == "oscillator_s2":
        return CModel(
            name,
            [
                CVar("F", causality="input", start=0.0, unit="N"),
                CVar("x2", causality="output", initial="exact", start=0.0, unit="m"),
                _der("x2"),
                CVar("v2", causality="output", initial="exact", start=0.0, unit="m/s"),
                _der("v2"),
                CVar("m2", causality="parameter", variability="fixed", start=1.0, unit="kg"),
                CVar("c2", causality="parameter", variability="fixed", start=4 * math.pi**2, unit="N/m"),
                CVar("d2", causality="parameter", variability="fixed", start=0.0, unit="N.s/m"),
            ],
            me=False,
            stop_time=2.0,
            step_size=1e-3,
        )
    if name == "hostile":
        return CModel(
            name,
            [
                CVar("u", causality="input", start=0.0),
                CVar("y", causality="output", depends_on=("u",), description="u + what the attack achieved"),
                CVar("attack", "Integer", causality="parameter", variability="fixed", start=0),
                CVar("result", causality="output", description="what the attack achieved"),
                CVar("done", causality="local"),
            ],
            me=False,
            stop_time=2.0,
            step_size=0.5,
        )
    raise KeyError(name)


def build(
    name: str,
    out: Path,
    version: int = 2,
    *,
    me: bool = True,
    cs: bool = True,
    tag: str = "",
    variable_step: bool = True,
    edit: tuple[str, str] | None = None,
    define: dict[str, str] | None = None,
    state: bool = True,
    interpolate: bool = False,
) -> Path:
    """Compile test model ``name`` into ``out/<name><tag>.fmu``.

    ``variable_step=False`` declares canHandleVariableCommunicationStepSize="false";
    ``edit`` replaces one piece of the modelDescription (to make a defective FMU).
    """
    m = spec(name)
    m.me = m.me and me
    m.cs = m.cs and cs
    m.can_handle_variable_step = variable_step
    m.state = state
    m.interpolate_inputs = interpolate
    md = model_description(m, version)
    if edit is not None:
        assert edit[0] in md, edit[0]
        md = md.replace(*edit)
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_shared(
            [MODELS / f"{name}.c"],
            Path(tmp) / f"{name}{fmpy.sharedLibraryExtension}",
            include=[SKELETON, MODELS],
            defines={**defines(m, version), **(define or {})},
        )
        fmu = pack(out / f"{name}{tag}.fmu", md.encode(), lib, name, version)
    if name == "resource":
        import zipfile

        with zipfile.ZipFile(fmu, "a") as zf:
            zf.writestr("resources/y.txt", "a")
    return fmu
