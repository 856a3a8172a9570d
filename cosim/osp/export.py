"""Writing OSP-IS: FMUs' model descriptions, and a system as libcosim's OspSystemStructure.

:func:`describe` derives an FMU's variable groups from its modelDescription: the inputs and
outputs that share a name's stem (``tau.X`` ... ``tau.N``, ``thrust[1]`` ...) form a group,
split by quantity (from the unit's dimension: newtons a Force, newton-metres a Torque,
m/s a LinearVelocity ...) and by causality; a quantity of up to three variables with axis
letters (x/y/z, X/Y/Z, K/M/N, u/v/w, p/q/r, phi/theta/psi, n/e/d) gets its axes; a stem with
several quantities is a Generic group of them. ``cosim build`` writes it into every FMU
(:data:`~cosim.osp.model_description.INSIDE_FMU`) and beside it
(``<modelName>_OspModelDescription.xml``, where libcosim looks).

:func:`export_osp` (``cosim export-osp SYSTEM DIR``) writes ``DIR/OspSystemStructure.xml``,
the FMUs (``DIR/fmus``) and their OSP-IS descriptions: simulators with their steps and
initial values (the SSD's parameter values, resolved), variable connections, and a
LinearTransformation function for every connection that converts units or scales.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

from ..fmi import FmuModel
from ..units import BUILTIN_UNITS
from .model_description import INSIDE_FMU, find_model_description

__all__ = ["describe", "export_osp", "ship_description"]

_NS = "https://open-simulation-platform.com/OspModelDescription/1.0.1"
_SYS_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
#: quantity of a unit dimension (kg, m, s, A, K, mol, cd, rad)
_QUANTITY = {
    (1, 1, -2, 0, 0, 0, 0, 0): "Force",
    (1, 2, -2, 0, 0, 0, 0, 0): "Torque",
    (0, 1, -1, 0, 0, 0, 0, 0): "LinearVelocity",
    (0, 0, -1, 0, 0, 0, 0, 1): "AngularVelocity",
    (0, 1, 0, 0, 0, 0, 0, 0): "LinearDisplacement",
    (0, 0, 0, 0, 0, 0, 0, 1): "AngularDisplacement",
    (0, 1, -2, 0, 0, 0, 0, 0): "LinearAcceleration",
    (0, 0, -2, 0, 0, 0, 0, 1): "AngularAcceleration",
    (1, -1, -2, 0, 0, 0, 0, 0): "Pressure",
    (1, 2, -3, -1, 0, 0, 0, 0): "Voltage",
    (0, 0, 0, 1, 0, 0, 0, 0): "Current",
    (0, 3, -1, 0, 0, 0, 0, 0): "VolumeFlowRate",
    (0, 3, 0, 0, 0, 0, 0, 0): "Volume",
}
_AXES = {
    **dict.fromkeys(("x", "X", "u", "p", "phi", "n", "K"), "x"),
    **dict.fromkeys(("y", "Y", "v", "q", "theta", "e", "M"), "y"),
    **dict.fromkeys(("z", "Z", "w", "r", "psi", "d", "N"), "z"),
}
_STEM = re.compile(r"^(.*?)(?:\.([A-Za-z]+)|\[(\d+)\])$")


def _stem(name: str) -> tuple[str, str | None]:
    m = _STEM.match(name)
    if not m:
        return name, None
    return m.group(1), m.group(2) or m.group(3)


def _quantity(model: FmuModel, unit: str | None) -> str | None:
    if not unit:
        return None
    u = model.units.get(unit) or BUILTIN_UNITS.get(unit)
    if u is None:
        return None
    key = tuple(int(e) for e in u.exponents)
    return next((q for exps, q in _QUANTITY.items() if exps == key), None)


def describe(model: FmuModel) -> str:
    """Return the OSP-IS model description (1.0.1) of an FMU's inputs and outputs, or "" if none fit."""
    stems: dict[str, list[Any]] = {}
    for v in model.variables:
        if v.causality in ("input", "output") and v.signal_type == "Real":
            stems.setdefault(_stem(v.name)[0], []).append(v)
    groups = []
    for stem, vs in stems.items():
        parts: dict[tuple[str, str], list[Any]] = {}
        for v in vs:
            parts.setdefault((_quantity(model, v.unit) or "Generic", v.causality), []).append(v)
        inner = []
        for (kind, causality), members in parts.items():
            suffixes = [_stem(v.name)[1] for v in members]
            axes = [_AXES.get(s or "") for s in suffixes]
            with_axes = kind != "Generic" and len(members) <= 3 and all(axes) and len(set(axes)) == len(axes)
            rows = "".join(
                f"<Variable ref={quoteattr(v.name)}"
                + (f" unit={quoteattr(v.unit)}" if v.unit else "")
                + (f' axis="{a}"' if with_axes else "")
                + "/>"
                for v, a in zip(members, axes, strict=True)
            )
            tag = kind if len(members) <= 3 else "Generic"
            name = stem if len(parts) == 1 else f"{stem}.{kind[0].lower() + kind[1:]}"
            if len(parts) > 1 and len({c for _, c in parts}) > 1:
                name += f".{causality}"
            inner.append(f"<{tag} name={quoteattr(name)}>{rows}</{tag}>")
        if len(inner) == 1:
            groups.append("    " + inner[0])
        else:
            groups.append(f"    <Generic name={quoteattr(stem)}>" + "".join(inner) + "</Generic>")
    if not groups:
        return ""
    return (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f'<OspModelDescription xmlns="{_NS}" version="1.0">\n  <VariableGroups>\n'
        + "\n".join(groups)
        + "\n  </VariableGroups>\n</OspModelDescription>\n"
    )


def ship_description(fmu: Path, model: FmuModel, text: str | None = None) -> Path | None:
    """Write an FMU's OSP-IS description (``text``, else :func:`describe`'s) into it and beside it."""
    text = text if text is not None else describe(model)
    if not text:
        return None
    beside = fmu.parent / f"{model.model_name}_OspModelDescription.xml"
    beside.write_text(text)
    with zipfile.ZipFile(fmu) as zf:
        present = INSIDE_FMU in zf.namelist() and zf.read(INSIDE_FMU).decode() == text
        names = zf.namelist()
    if not present:
        if INSIDE_FMU in names:  # another version: rewrite the archive without it
            with zipfile.ZipFile(fmu) as zf:
                items = [(i, zf.read(i.filename)) for i in zf.infolist() if i.filename != INSIDE_FMU]
            with zipfile.ZipFile(fmu, "w") as zf:
                for info, data in items:
                    zf.writestr(info, data)
        with zipfile.ZipFile(fmu, "a") as zf:
            info = zipfile.ZipInfo(INSIDE_FMU, (1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, text)
    return beside


def _value_xml(value: Any, fmi_type: str) -> str:
    if isinstance(value, bool) or fmi_type == "Boolean":
        return f'<Boolean value="{"true" if value else "false"}"/>'
    if fmi_type in ("Integer", "Enumeration") or isinstance(value, int):
        return f'<Integer value="{int(value)}"/>'
    if isinstance(value, str):
        return f"<String value={quoteattr(value)}/>"
    return f'<Real value="{float(value)!r}"/>'


def _endpoint(simulator: str, variable: str) -> str:
    return f"<Variable simulator={quoteattr(simulator)} name={quoteattr(variable)}/>"


def _copy(fmu: Path, folder: Path, name: str, model: FmuModel, taken: set[str]) -> str:
    """Copy an FMU (and its OSP-IS description) into the export; return its file name there."""
    target = folder / (fmu.name if fmu.name not in taken else f"{name}_{fmu.name}")
    shutil.copyfile(fmu, target)
    md = find_model_description(fmu, model.model_name, None)
    desc = folder / f"{model.model_name}_OspModelDescription.xml"
    if md is not None and not desc.exists():
        with zipfile.ZipFile(fmu) as zf:
            inside = INSIDE_FMU in zf.namelist()
            desc.write_bytes(zf.read(INSIDE_FMU) if inside else Path(md.path).read_bytes())
    return target.name


def export_osp(system: str | Path, out: str | Path) -> tuple[Path, list[str]]:
    """Write the system as an OSP system structure into folder ``out``; return it and what it leaves out."""
    from ..execution import Execution, RunOptions
    from ..system import load_system

    s = load_system(system)
    ex = Execution(s, RunOptions())
    out = Path(out)
    fmus = out / "fmus"
    fmus.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    copied: dict[str, str] = {}
    sims = []
    by_comp: dict[str, list[str]] = {}
    for a in s.parameters:
        if a.port.component not in s.components:
            notes.append(f"the system parameter {a.port.name} is not written (OSP has no system connector)")
            continue
        values = a.value if isinstance(a.value, tuple | list) else (a.value,)
        if len(values) != 1:
            notes.append(f"the array value of {a.port.name} is not written")
            continue
        by_comp.setdefault(a.port.component, []).append(
            f"        <InitialValue variable={quoteattr(a.port.variable.name)}>"
            f"{_value_xml(values[0], a.port.variable.type)}</InitialValue>"
        )
    for name, comp in s.components.items():
        fmu = Path(comp.model.path)
        if str(fmu) not in copied:
            copied[str(fmu)] = _copy(fmu, fmus, name, comp.model, set(copied.values()))
        dec = ex.decimations.get(name, 1)
        attrs = f' stepSize="{dec * ex.grid.h0!r}"' if dec != 1 else ""
        body = by_comp.get(name)
        inner = ""
        if body:
            inner = "\n      <InitialValues>\n" + "\n".join(body) + "\n      </InitialValues>\n    "
        source = quoteattr("fmus/" + copied[str(fmu)])
        sims.append(f"    <Simulator name={quoteattr(name)} source={source}{attrs}>{inner}</Simulator>")
    functions, conns = [], []
    for i, c in enumerate(s.connections):
        if c.source.component not in s.components or c.target.component not in s.components:
            notes.append(f"the connection {c.source.name} -> {c.target.name} (of the system) is left out")
            continue
        factor, offset = c.conversion.a, c.conversion.b
        src = _endpoint(c.source.component, c.source.variable.name)
        dst = _endpoint(c.target.component, c.target.variable.name)
        if c.conversion.is_identity:
            conns.append(f"    <VariableConnection>{src}{dst}</VariableConnection>")
            continue
        fn = quoteattr(f"convert_{i}_{c.target.component}_{c.target.variable.name}".replace(" ", "_"))
        functions.append(f'    <LinearTransformation name={fn} factor="{factor!r}" offset="{offset!r}"/>')
        conns.append(f'    <SignalConnection>{src}<Signal function={fn} name="in"/></SignalConnection>')
        conns.append(f'    <SignalConnection><Signal function={fn} name="out"/>{dst}</SignalConnection>')
    if ex.stop_when:
        notes.append(f"the stop condition ({ex.stop_when}) is left out: OSP has none (stop on it yourself)")
    text = (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f'<OspSystemStructure xmlns="{_SYS_NS}" version="0.1">\n'
        f"  <StartTime>{ex.start_time!r}</StartTime>\n  <EndTime>{ex.stop_time!r}</EndTime>\n"
        f"  <BaseStepSize>{ex.grid.h0!r}</BaseStepSize>\n  <Algorithm>fixedStep</Algorithm>\n"
        "  <Simulators>\n" + "\n".join(sims) + "\n  </Simulators>\n"
        + ("  <Functions>\n" + "\n".join(functions) + "\n  </Functions>\n" if functions else "")
        + "  <Connections>\n" + "\n".join(conns) + "\n  </Connections>\n</OspSystemStructure>\n"
    )
    path = out / "OspSystemStructure.xml"
    path.write_text(text)
    return path, notes
