"""Write the modelDescription.xml (FMI 2.0 or 3.0) of a C FMU built on the cfmu skeleton.

A model lists its variables once (:class:`CVar`); this module gives them the skeleton's
value references (``VR_REAL + slot`` for Float64, ``VR_INT + slot``, ``VR_BOOL + slot``),
writes the ModelStructure the standard requires (outputs with their dependencies,
derivatives, FMI 3.0 event indicators, initial unknowns), and the matching C defines
for the model file.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from xml.sax.saxutils import quoteattr

__all__ = ["CVar", "CModel", "model_description", "defines"]

VR_REAL, VR_INT, VR_BOOL, VR_TIME = 0, 1000, 2000, 3000


@dataclass(frozen=True)
class CVar:
    """One variable: ``type`` is Real, Integer or Boolean; ``size`` > 1 is an FMI 3.0 array."""

    name: str
    type: str = "Real"
    causality: str = "local"
    variability: str = "continuous"
    initial: str | None = None
    start: float | int | bool | tuple[float, ...] | None = None
    unit: str | None = None
    description: str = ""
    #: for a derivative: the name of its state
    derivative_of: str | None = None
    size: int = 1
    #: outputs: the inputs (names) they depend on directly; None = all
    depends_on: tuple[str, ...] | None = ()
    #: an event indicator (FMI 3.0 lists it in the ModelStructure; FMI 2.0 counts it)
    indicator: bool = False


@dataclass
class CModel:
    """A C model's interface: identifier, variables, interfaces and experiment."""

    identifier: str
    variables: list[CVar]
    me: bool = True
    cs: bool = True
    start_time: float = 0.0
    stop_time: float = 1.0
    step_size: float | None = None
    tolerance: float | None = None
    description: str = ""
    can_handle_variable_step: bool = True
    needs_completed_integrator_step: bool = False
    #: declare the FMU state functions (the skeleton implements them either way)
    state: bool = True
    #: co-simulation FMI 2.0: follow the Real inputs' first and second derivatives over a step
    interpolate_inputs: bool = False
    slots: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        counters = {"Real": 0, "Integer": 0, "Boolean": 0}
        for v in self.variables:
            self.slots[v.name] = counters[v.type]
            counters[v.type] += v.size
        self.counts = counters
        self.n_indicators = sum(v.size for v in self.variables if v.indicator)

    def vr(self, name: str) -> int:
        """Return the value reference of a variable."""
        v = next(x for x in self.variables if x.name == name)
        base = {"Real": VR_REAL, "Integer": VR_INT, "Boolean": VR_BOOL}[v.type]
        return base + self.slots[name]

    @property
    def states(self) -> list[CVar]:
        """The continuous states, in the order of their derivatives."""
        by = {v.name: v for v in self.variables}
        return [by[v.derivative_of] for v in self.variables if v.derivative_of]

    @property
    def token(self) -> str:
        """A stable instantiation token (a hash of the interface)."""
        h = hashlib.sha256(repr((self.identifier, self.variables)).encode()).hexdigest()
        return "{" + f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}" + "}"


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.17g}"
    if isinstance(v, tuple):
        return " ".join(_fmt(x) for x in v)
    return str(v)


def _attrs(**kw: object) -> str:
    return "".join(f" {k}={quoteattr(_fmt(v))}" for k, v in kw.items() if v is not None)


def model_description(m: CModel, version: int) -> str:
    """Return the modelDescription.xml text for FMI ``version`` 2 or 3."""
    return _fmi2(m) if version == 2 else _fmi3(m)


def _fmi2(m: CModel) -> str:
    index = {v.name: i + 1 for i, v in enumerate(m.variables)}
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription"
        + _attrs(
            fmiVersion="2.0",
            modelName=m.identifier,
            guid=m.token,
            description=m.description or None,
            generationTool="cosim cfmu skeleton",
            variableNamingConvention="structured",
            numberOfEventIndicators=m.n_indicators,
        )
        + ">",
    ]
    if m.me:
        out.append(
            "  <ModelExchange"
            + _attrs(
                modelIdentifier=m.identifier,
                completedIntegratorStepNotNeeded=None if m.needs_completed_integrator_step else True,
                canGetAndSetFMUstate=m.state or None,
                canSerializeFMUstate=m.state or None,
            )
            + "/>"
        )
    if m.cs:
        out.append(
            "  <CoSimulation"
            + _attrs(
                modelIdentifier=m.identifier,
                canHandleVariableCommunicationStepSize=m.can_handle_variable_step,
                canInterpolateInputs=m.interpolate_inputs or None,
                maxOutputDerivativeOrder=2 if m.interpolate_inputs else None,
                canGetAndSetFMUstate=m.state or None,
                canSerializeFMUstate=m.state or None,
            )
            + "/>"
        )
    units = sorted({v.unit for v in m.variables if v.unit})
    if units:
        out.append("  <UnitDefinitions>")
        out += [f"    <Unit name={quoteattr(u)}/>" for u in units]
        out.append("  </UnitDefinitions>")
    out.append(
        "  <DefaultExperiment"
        + _attrs(startTime=m.start_time, stopTime=m.stop_time, tolerance=m.tolerance, stepSize=m.step_size)
        + "/>"
    )
    out.append("  <ModelVariables>")
    for v in m.variables:
        if v.size != 1:
            raise ValueError(f"{m.identifier}.{v.name}: FMI 2.0 has no arrays")
        tag = {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean"}[v.type]
        inner = _attrs(
            start=v.start,
            unit=v.unit,
            derivative=index[v.derivative_of] if v.derivative_of else None,
        )
        out.append(
            "    <ScalarVariable"
            + _attrs(
                name=v.name,
                valueReference=m.vr(v.name),
                description=v.description or None,
                causality=v.causality,
                variability=v.variability,
                initial=v.initial,
            )
            + f"><{tag}{inner}/></ScalarVariable>"
        )
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    outputs = [v for v in m.variables if v.causality == "output"]
    inputs = [v.name for v in m.variables if v.causality == "input"]
    if outputs:
        out.append("    <Outputs>")
        for v in outputs:
            deps = inputs if v.depends_on is None else list(v.depends_on)
            dep = " ".join(str(index[d]) for d in deps)
            out.append(f'      <Unknown index="{index[v.name]}" dependencies="{dep}"/>')
        out.append("    </Outputs>")
    ders = [v for v in m.variables if v.derivative_of]
    if ders:
        out.append("    <Derivatives>")
        out += [f'      <Unknown index="{index[v.name]}"/>' for v in ders]
        out.append("    </Derivatives>")
    init = [
        v
        for v in m.variables
        if (v.causality == "output" and v.initial in (None, "approx", "calculated"))
        or (v.derivative_of is not None)
        or (v.causality == "calculatedParameter")
        or (v.initial in ("approx", "calculated") and any(v.name == s.name for s in m.states))
    ]
    if init:
        out.append("    <InitialUnknowns>")
        out += [f'      <Unknown index="{index[v.name]}"/>' for v in init]
        out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def _fmi3(m: CModel) -> str:
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<fmiModelDescription"
        + _attrs(
            fmiVersion="3.0",
            modelName=m.identifier,
            instantiationToken=m.token,
            description=m.description or None,
            generationTool="cosim cfmu skeleton",
            variableNamingConvention="structured",
        )
        + ">",
    ]
    if m.me:
        out.append(
            "  <ModelExchange"
            + _attrs(
                modelIdentifier=m.identifier,
                needsCompletedIntegratorStep=m.needs_completed_integrator_step,
                canGetAndSetFMUState=m.state or None,
                canSerializeFMUState=m.state or None,
            )
            + "/>"
        )
    if m.cs:
        out.append(
            "  <CoSimulation"
            + _attrs(
                modelIdentifier=m.identifier,
                canHandleVariableCommunicationStepSize=m.can_handle_variable_step,
                hasEventMode=None,
                canGetAndSetFMUState=m.state or None,
                canSerializeFMUState=m.state or None,
            )
            + "/>"
        )
    units = sorted({v.unit for v in m.variables if v.unit})
    if units:
        out.append("  <UnitDefinitions>")
        out += [f"    <Unit name={quoteattr(u)}/>" for u in units]
        out.append("  </UnitDefinitions>")
    out.append(
        "  <DefaultExperiment"
        + _attrs(startTime=m.start_time, stopTime=m.stop_time, tolerance=m.tolerance, stepSize=m.step_size)
        + "/>"
    )
    out.append("  <ModelVariables>")
    out.append(
        f'    <Float64 name="time" valueReference="{VR_TIME}" causality="independent"'
        ' variability="continuous"/>'
    )
    by_name = {v.name: v for v in m.variables}
    for v in m.variables:
        tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[v.type]
        attrs = _attrs(
            name=v.name,
            valueReference=m.vr(v.name),
            description=v.description or None,
            causality=v.causality,
            variability=v.variability,
            initial=v.initial,
            start=v.start,
            unit=v.unit,
            derivative=m.vr(v.derivative_of) if v.derivative_of else None,
        )
        if v.size > 1:
            out.append(f'    <{tag}{attrs}><Dimension start="{v.size}"/></{tag}>')
        else:
            out.append(f"    <{tag}{attrs}/>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    inputs = [v.name for v in m.variables if v.causality == "input"]
    for v in m.variables:
        if v.causality == "output":
            deps = inputs if v.depends_on is None else list(v.depends_on)
            dep = " ".join(str(m.vr(d)) for d in deps)
            out.append(f'    <Output valueReference="{m.vr(v.name)}" dependencies="{dep}"/>')
    for v in m.variables:
        if v.derivative_of:
            out.append(f'    <ContinuousStateDerivative valueReference="{m.vr(v.name)}"/>')
    for v in m.variables:
        if (v.causality == "output" and v.initial in (None, "approx", "calculated")) or v.derivative_of:
            out.append(f'    <InitialUnknown valueReference="{m.vr(v.name)}"/>')
    for v in m.variables:
        if v.indicator:
            out.append(f'    <EventIndicator valueReference="{m.vr(v.name)}"/>')
    _ = by_name
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


def defines(m: CModel, version: int) -> dict[str, str]:
    """Return the C defines that tie a model file to its modelDescription."""
    d = {
        "FMI_VERSION": str(version),
        "MODEL_IDENTIFIER": m.identifier,
        "INSTANTIATION_TOKEN": f'"{m.token}"',
        "N_REAL": str(m.counts["Real"]),
        "N_INT": str(m.counts["Integer"]),
        "N_BOOL": str(m.counts["Boolean"]),
        "N_STATES": str(len(m.states)),
        "N_INDICATORS": str(m.n_indicators),
    }
    if m.me:
        d["ME"] = "1"
    if m.cs:
        d["CS"] = "1"
    if m.states:
        ders = [v for v in m.variables if v.derivative_of]
        d["STATE_SLOTS"] = "{" + ",".join(str(m.slots[s.name]) for s in m.states) + "}"
        d["DER_SLOTS"] = "{" + ",".join(str(m.slots[v.name]) for v in ders) + "}"
    inputs = [v for v in m.variables if v.causality == "input" and v.type == "Real"]
    if m.interpolate_inputs and m.cs and version == 2 and inputs:
        d["INPUT_SLOTS"] = "{" + ",".join(str(m.slots[v.name]) for v in inputs) + "}"
    arrays = [v for v in m.variables if v.size > 1]
    if arrays:
        d["ARRAYS"] = "{" + ",".join(f"{{{m.vr(v.name)},{v.size}}}" for v in arrays) + "}"
    for v in m.variables:
        key = "S_" + "".join(c if c.isalnum() else "_" for c in v.name).upper()
        d[key] = str(m.slots[v.name])
    return d
