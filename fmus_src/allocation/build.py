"""Build allocation.fmu: CasADi generates the QP solver's C code with the thruster geometry
baked in; the hand-written FMI layer (allocation.c) wraps it; the system compiler builds it.
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))

import casadi as ca  # noqa: E402

from components.allocation import qp_function, unconstrained_function  # noqa: E402
from components.thrusters import Thrusters  # noqa: E402
from fmus_src.common.c_fmu import compile_shared, pack  # noqa: E402

_TAU = (("X", "N"), ("Y", "N"), ("Z", "N"), ("K", "N.m"), ("M", "N.m"), ("N", "N.m"))
_W = (1.0, 1.0, 1.0, 0.1, 0.1, 1.0)


def model_description(guid: str) -> str:
    v = []
    for i, (n, u) in enumerate(_TAU):
        v.append(
            f'<ScalarVariable name="tau.{n}" valueReference="{i}" causality="input" variability="continuous" '
            f'description="wrench to allocate, body frame"><Real unit="{u}" start="0"/></ScalarVariable>'
        )
    for i in range(8):
        v.append(
            f'<ScalarVariable name="thrust_sp[{i + 1}]" valueReference="{6 + i}" causality="output" '
            f'variability="continuous" initial="calculated" description="thrust setpoint {i + 1}">'
            '<Real unit="N"/></ScalarVariable>'
        )
    v.append(
        '<ScalarVariable name="residual" valueReference="14" causality="output" variability="continuous" '
        'initial="calculated" description="|W (B f - tau)|, the weighted wrench error"><Real unit="N"/></ScalarVariable>'
    )
    for i, ((n, _), w) in enumerate(zip(_TAU, _W, strict=True)):
        v.append(
            f'<ScalarVariable name="w.{n}" valueReference="{15 + i}" causality="parameter" variability="fixed" '
            f'description="weight of the {n} error"><Real unit="1" start="{w}" min="0"/></ScalarVariable>'
        )
    v.append(
        '<ScalarVariable name="lambda" valueReference="21" causality="parameter" variability="fixed" '
        'description="effort weight"><Real unit="1" start="0.001" min="1e-9"/></ScalarVariable>'
    )
    v.append(
        '<ScalarVariable name="f_max" valueReference="22" causality="parameter" variability="fixed" '
        'description="forward thrust limit"><Real unit="N" start="150" min="0"/></ScalarVariable>'
    )
    v.append(
        '<ScalarVariable name="f_min" valueReference="23" causality="parameter" variability="fixed" '
        'description="reverse thrust limit (negative)"><Real unit="N" start="-112" max="0"/></ScalarVariable>'
    )
    v.append(
        '<ScalarVariable name="status" valueReference="0" causality="output" variability="discrete" '
        'initial="calculated" description="0: solved, 1: the solver failed"><Integer/></ScalarVariable>'
    )
    deps = " ".join(str(i + 1) for i in range(6))
    kinds = " ".join(["dependent"] * 6)
    outs = "".join(
        f'<Unknown index="{7 + i}" dependencies="{deps}" dependenciesKind="{kinds}"/>' for i in range(9)
    )
    outs += f'<Unknown index="25" dependencies="{deps}" dependenciesKind="{kinds}"/>'
    inits = "".join(f'<Unknown index="{7 + i}"/>' for i in range(9)) + '<Unknown index="25"/>'
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="allocation" guid="{guid}"\n'
        '  description="Constrained thruster allocation (CasADi-generated active-set QP, C)"\n'
        '  generationTool="cosim fmus_src/allocation (CasADi code generation + hand-written FMI layer)"\n'
        '  variableNamingConvention="structured">\n'
        '  <CoSimulation modelIdentifier="allocation" canHandleVariableCommunicationStepSize="true"\n'
        '    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"\n'
        '    canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>\n'
        '  <UnitDefinitions><Unit name="N"><BaseUnit kg="1" m="1" s="-2"/></Unit>'
        '<Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit><Unit name="1"><BaseUnit/></Unit></UnitDefinitions>\n'
        '  <LogCategories><Category name="logStatusError"/></LogCategories>\n'
        '  <DefaultExperiment startTime="0" stepSize="0.1"/>\n'
        "  <ModelVariables>\n    " + "\n    ".join(v) + "\n  </ModelVariables>\n"
        f"  <ModelStructure><Outputs>{outs}</Outputs><InitialUnknowns>{inits}</InitialUnknowns></ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def generate(folder: Path) -> list[Path]:
    """Write allocation_qp.c/.h and allocation_geometry.h into ``folder``."""
    matrix = Thrusters().matrix
    cg = ca.CodeGenerator("allocation_qp.c", {"with_header": True})
    cg.add(qp_function(matrix))
    cg.add(unconstrained_function(matrix))
    cg.generate(str(folder) + "/")
    rows = ",\n".join("  {" + ", ".join(repr(float(x)) for x in row) + "}" for row in matrix)
    (folder / "allocation_geometry.h").write_text(
        "/* Configuration matrix B (6 x 8) of the default thruster geometry, written by build.py. */\n"
        f"static const double ALLOCATION_B[6][8] = {{\n{rows}\n}};\n"
    )
    return [folder / "allocation_qp.c", folder / "allocation_qp.h", folder / "allocation_geometry.h"]


def build(out: Path) -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        generated = generate(d)
        sources = [HERE / "allocation.c", d / "allocation_qp.c"]
        lib = compile_shared(sources, d / "allocation.so", include=[d])
        h = hashlib.sha256()
        for f in [*sources, *generated]:
            h.update(f.read_bytes())
        guid = "{" + h.hexdigest()[:32] + "}"
        return pack(
            out / "allocation.fmu",
            model_description(guid).encode(),
            lib,
            "allocation",
            sources=[HERE / "allocation.c", *generated],
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=REPO / "build" / "fmus")
    print(build(ap.parse_args().out))
