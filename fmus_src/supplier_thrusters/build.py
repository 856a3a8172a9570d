"""Build supplier_thrusters.fmu: a supplier-style eight-thruster bank in C (FMI 2.0).

Its modelDescription declares the supplier's units with their SI definitions (kgf, g/cm3,
rpm, %, kW), which is what lets a master convert them to the slot's N and kg/m3.
"""

from __future__ import annotations

import hashlib
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

import argparse  # noqa: E402

import fmpy  # noqa: E402

from fmus_src.common.c_fmu import REPO, compile_shared, pack  # noqa: E402

UNITS = """  <UnitDefinitions>
    <Unit name="kgf"><BaseUnit kg="1" m="1" s="-2" factor="9.80665"/></Unit>
    <Unit name="g/cm3"><BaseUnit kg="1" m="-3" factor="1000"/></Unit>
    <Unit name="rpm"><BaseUnit s="-1" factor="0.016666666666666666"/></Unit>
    <Unit name="%"><BaseUnit factor="0.01"/></Unit>
    <Unit name="kW"><BaseUnit kg="1" m="2" s="-3" factor="1000"/></Unit>
    <Unit name="s"><BaseUnit s="1"/></Unit>
    <Unit name="m"><BaseUnit m="1"/></Unit>
    <Unit name="1"><BaseUnit/></Unit>
  </UnitDefinitions>
"""


def model_description(guid: str) -> str:
    v: list[str] = []

    def real(
        name: str, vr: int, causality: str, unit: str, desc: str, start: float | None = None, **kw: str
    ) -> None:
        var = {"input": "continuous", "output": "continuous", "parameter": "fixed"}[causality]
        init = ' initial="calculated"' if causality == "output" else ""
        s = f' start="{start!r}"' if start is not None else ""
        extra = "".join(f' {k}="{x}"' for k, x in kw.items())
        v.append(
            f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
            f'variability="{var}"{init} description="{desc}"><Real unit="{unit}"{s}{extra}/></ScalarVariable>'
        )

    for k in range(8):
        real(f"Thruster{k + 1}.ForceDemand", k, "input", "kgf", f"force demand, thruster {k + 1}", 0.0)
    real("WaterDensity", 8, "input", "g/cm3", "density of the water", 1.025, min="0.9", max="1.2")
    for k in range(8):
        real(f"Thruster{k + 1}.Force", 9 + k, "output", "kgf", f"delivered force, thruster {k + 1}")
    for k in range(8):
        real(f"Thruster{k + 1}.Speed", 17 + k, "output", "rpm", f"rotor speed, thruster {k + 1}")
    for k in range(8):
        real(f"Thruster{k + 1}.Load", 25 + k, "output", "%", f"load, thruster {k + 1}", min="0", max="100")
    real("TotalPower", 33, "output", "kW", "electrical power of the bank", min="0")
    real("TimeConstant", 34, "parameter", "s", "rotor spin-up time constant", 0.15, min="0")
    real("ForwardMax", 35, "parameter", "kgf", "forward force limit", 150.0 / 9.80665, min="0")
    real("ReverseMax", 36, "parameter", "kgf", "reverse force limit (positive)", 112.0 / 9.80665, min="0")
    real("Kt", 37, "parameter", "1", "thrust coefficient", 0.40, min="0")
    real("Diameter", 38, "parameter", "m", "propeller diameter", 0.10, min="0")
    real("Efficiency", 39, "parameter", "1", "electrical to jet power", 0.5, min="0.01", max="1")
    real("NominalDensity", 40, "parameter", "g/cm3", "density the drive is tuned for", 1.025, min="0.5")
    outs = "".join(f'<Unknown index="{10 + k}" dependencies="" dependenciesKind=""/>' for k in range(25))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="supplier_thrusters" guid="{guid}"\n'
        '  description="Eight-thruster bank (supplier model): force demand in kgf, lag, limits, rpm, load"\n'
        '  generationTool="hand-written C (cosim examples)" variableNamingConvention="structured"\n'
        '  numberOfEventIndicators="0">\n'
        '  <CoSimulation modelIdentifier="supplier_thrusters" canHandleVariableCommunicationStepSize="true"\n'
        '    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"\n'
        '    canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>\n'
        + UNITS
        + '  <DefaultExperiment stepSize="0.1"/>\n'
        "  <ModelVariables>\n" + "\n".join(v) + "\n  </ModelVariables>\n"
        f"  <ModelStructure><Outputs>{outs}</Outputs>"
        f"<InitialUnknowns>{outs}</InitialUnknowns></ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def build(out: Path) -> Path:
    src = HERE / "supplier_thrusters.c"
    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_shared([src], Path(tmp) / f"supplier_thrusters{fmpy.sharedLibraryExtension}")
        guid = "{" + hashlib.sha256(src.read_bytes() + Path(__file__).read_bytes()).hexdigest()[:32] + "}"
        return pack(
            out / "supplier_thrusters.fmu",
            model_description(guid).encode(),
            lib,
            "supplier_thrusters",
            sources=[src],
        )


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=REPO / "build" / "fmus")
    print(build(ap.parse_args().out))
