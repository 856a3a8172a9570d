"""An FMU file: safe extraction, its model description and its variables.

This wraps fmpy's modelDescription reader with cosim's own plain data model, so that
no fmpy object leaks out of :mod:`cosim.fmi`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import fmpy
from fmpy.model_description import ModelDescription
from fmpy.model_description import read_model_description as _fmpy_read

from ..archive import CACHE
from ..errors import FmuLoadError, InputError, ModelDescriptionError
from ..ssp.xml import parse_xml
from ..units import Unit

__all__ = ["Variable", "FmuModel", "load_model", "SIGNAL_TYPE"]

log = logging.getLogger(__name__)

#: The signal category (how the master stores it) of each FMI variable type.
SIGNAL_TYPE = {
    "Real": "Real",
    "Float64": "Real",
    "Float32": "Real",
    "Integer": "Integer",
    "Enumeration": "Integer",
    "Int8": "Integer",
    "UInt8": "Integer",
    "Int16": "Integer",
    "UInt16": "Integer",
    "Int32": "Integer",
    "UInt32": "Integer",
    "Int64": "Integer",
    "UInt64": "Integer",
    "Boolean": "Boolean",
    "String": "String",
    "Binary": "Binary",
    "Clock": "Clock",
}


@dataclass(frozen=True)
class Variable:
    """One FMU variable with the metadata the master needs (spec attribute names)."""

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    initial: str | None = None
    unit: str | None = None
    min: float | None = None
    max: float | None = None
    start: str | None = None
    description: str | None = None
    shape: tuple[int, ...] = ()
    #: for one element of an FMI 3.0 array: the array's name and the element's row-major index
    array: str | None = None
    index: int = 0

    @property
    def is_scalar(self) -> bool:
        """False for FMI 3.0 array variables, which cosim does not exchange yet."""
        return not self.shape

    @property
    def signal_type(self) -> str:
        """Real, Integer, Boolean, String, Binary or Clock."""
        return SIGNAL_TYPE.get(self.type, self.type)


def _num(v: object) -> float | None:
    if v is None:
        return None
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None


@dataclass
class FmuModel:
    """An extracted FMU: where it is, what it declares, and whether it runs here."""

    path: Path
    directory: Path
    sha256: str
    fmi_version: str
    model_identifier: str
    guid: str
    model_name: str
    variables: list[Variable]
    units: dict[str, Unit]
    #: output name -> names of the inputs it depends on directly (None: unknown, assume all)
    output_dependencies: dict[str, tuple[str, ...] | None]
    default_step: float | None
    default_start: float | None
    default_stop: float | None
    can_handle_variable_step: bool
    can_get_set_state: bool
    generation_tool: str | None
    description: ModelDescription = field(repr=False)
    validation_problems: tuple[str, ...] = ()
    #: the co-simulation and model-exchange model identifiers (None: no such interface)
    cs_identifier: str | None = None
    me_identifier: str | None = None
    default_tolerance: float | None = None
    #: model exchange: continuous states and event indicators (FMI 3.0: sums of sizes)
    n_states: int = 0
    n_event_indicators: int = 0
    #: model exchange: whether completedIntegratorStep must be called after each step
    needs_completed_integrator_step: bool = True
    #: whether its state can be serialized (canSerializeFMUstate; with can_get_set_state)
    can_serialize_state: bool = False
    #: co-simulation (FMI 2.0): whether it follows input derivatives over a step
    #: (canInterpolateInputs), and the highest derivative order it takes (maxOutputDerivativeOrder)
    can_interpolate_inputs: bool = False
    max_output_derivative_order: int = 0

    def __post_init__(self) -> None:
        self.by_name = {v.name: v for v in self.variables}

    @property
    def has_cs(self) -> bool:
        """Whether the FMU has a co-simulation interface."""
        return self.cs_identifier is not None

    @property
    def has_me(self) -> bool:
        """Whether the FMU has a model-exchange interface."""
        return self.me_identifier is not None

    def find(self, name: str) -> Variable | None:
        """Return the variable called ``name``, or one element of an FMI 3.0 array (``y[2]``, ``A[1,2]``).

        Element indices are 1-based and row-major, as cosim records them.
        """
        v = self.by_name.get(name)
        if v is not None or not name.endswith("]") or "[" not in name:
            return v
        base, _, idx = name[:-1].rpartition("[")
        arr = self.by_name.get(base)
        if arr is None or not arr.shape:
            return None
        try:
            index = [int(i) for i in idx.split(",")]
        except ValueError:
            return None
        if len(index) != len(arr.shape) or any(
            not 1 <= i <= d for i, d in zip(index, arr.shape, strict=True)
        ):
            return None
        flat = 0
        for i, d in zip(index, arr.shape, strict=True):
            flat = flat * d + (i - 1)
        import dataclasses

        return dataclasses.replace(arr, name=name, shape=(), array=base, index=flat)

    def enumeration_items(self, name: str) -> dict[str, int]:
        """Return the items (name -> value) of an Enumeration variable's declared type."""
        for mv in self.description.modelVariables:
            if mv.name == name and mv.declaredType is not None:
                return {it.name: int(it.value) for it in (getattr(mv.declaredType, "items", None) or [])}
        return {}

    @property
    def major(self) -> int:
        """The FMI major version: 1, 2 or 3."""
        return int(self.fmi_version.split(".")[0])

    def variable(self, name: str) -> Variable:
        """Return the variable called ``name``, with a helpful error if there is none."""
        try:
            return self.by_name[name]
        except KeyError:
            near = [n for n in self.by_name if n.lower().startswith(name.lower()[:3])][:5]
            hint = f" Similar names: {', '.join(near)}." if near else ""
            raise InputError(
                f"FMU '{self.path.name}' has no variable '{name}'.{hint} `cosim inspect` lists its variables."
            ) from None

    def binary_path(self, identifier: str | None = None) -> Path:
        """Return the shared library for this platform, or raise :class:`FmuLoadError`."""
        ext = fmpy.sharedLibraryExtension
        if self.major == 3:
            folder = self.directory / "binaries" / fmpy.platform_tuple
        else:
            folder = self.directory / "binaries" / fmpy.platform
        lib = folder / ((identifier or self.model_identifier) + ext)
        if not lib.exists():
            present = (
                sorted(p.name for p in (self.directory / "binaries").glob("*") if p.is_dir())
                if (self.directory / "binaries").exists()
                else []
            )
            raise FmuLoadError(
                f"FMU '{self.path}' has no binary for this platform: expected "
                f"'{lib.relative_to(self.directory)}', the archive has binaries for "
                f"{present or 'no platform'}. Ask the FMU's supplier for a "
                f"{fmpy.platform_tuple} build, or build it from source if it ships sources."
            )
        return lib


def _check_xml(directory: Path, path: Path) -> None:
    md = directory / "modelDescription.xml"
    try:
        data = md.read_bytes()
    except OSError as e:
        raise ModelDescriptionError(
            f"FMU '{path}' has no modelDescription.xml at its root; it is not a valid FMU."
        ) from e
    parse_xml(data, f"{path}!/modelDescription.xml", ModelDescriptionError)


def _read(directory: Path, path: Path) -> tuple[ModelDescription, tuple[str, ...]]:
    """Read the modelDescription: validated; else leniently; else after repairing its defects.

    A defect the master can work around without risk (an illegal causality/variability
    pair, a dangling declaredType or ModelStructure index) is repaired in a copy, with a
    warning, and the FMU runs. A defect that would make the master address the wrong
    memory or function (no value reference, no model identifier) is refused.
    """
    _check_xml(directory, path)
    try:
        return _fmpy_read(str(directory), validate=True), ()
    except Exception as first:  # fmpy raises plain exceptions; re-read leniently
        problems = tuple(getattr(first, "problems", None) or [str(first)])
    try:
        md = _fmpy_read(str(directory), validate=False)
    except Exception as e:
        md, repairs = _read_repaired(directory, path, e)
        problems = (*problems, *repairs)
    _refuse_dangerous(md, path)
    log.warning(
        "FMU '%s': the modelDescription does not validate (%s); running it anyway.",
        path.name,
        "; ".join(problems[:3]),
    )
    return md, problems


def _refuse_dangerous(md: ModelDescription, path: Path) -> None:
    """Refuse what running would get wrong silently: FMI 3.0 variables sharing a value reference."""
    if not (md.fmiVersion or "").startswith("3"):
        return  # FMI 1.0/2.0: variables of one type sharing a value reference are aliases
    seen: dict[int, str] = {}
    for v in md.modelVariables:
        vr = int(v.valueReference)
        if vr in seen:
            raise ModelDescriptionError(
                f"The modelDescription.xml of FMU '{path}' gives variables '{seen[vr]}' and '{v.name}' the "
                f"same valueReference {vr}; FMI 3.0 has no aliases, so setting one would change the other. "
                "cosim refuses to run it: regenerate the FMU with its exporting tool or ask its supplier."
            )
        seen[vr] = v.name


#: legal variabilities per causality (FMI 2.0 and 3.0), the first the one a repair picks
_LEGAL = {
    "parameter": ("fixed", "tunable"),
    "calculatedParameter": ("fixed", "tunable"),
    "structuralParameter": ("fixed", "tunable"),
    "input": ("continuous", "discrete"),
    "output": ("continuous", "discrete", "constant"),
    "local": ("continuous", "discrete", "constant", "fixed", "tunable"),
    "independent": ("continuous",),
}
_REAL_TYPES = {"Real", "Float64", "Float32"}


def _read_repaired(directory: Path, path: Path, error: Exception) -> tuple[ModelDescription, list[str]]:
    import tempfile

    from lxml import etree

    root = parse_xml((directory / "modelDescription.xml").read_bytes(), f"{path}!/modelDescription.xml")
    repairs: list[str] = []
    fatal: list[str] = []
    v3 = (root.get("fmiVersion") or "").startswith("3")
    if v3:
        variables = [e for e in root.iterfind("ModelVariables/*") if isinstance(e.tag, str)]
    else:
        variables = list(root.iterfind("ModelVariables/ScalarVariable"))
    types = {t.get("name") for t in root.iterfind("TypeDefinitions/*")}
    for i, var in enumerate(variables):
        name = var.get("name") or f"#{i + 1}"
        vr = var.get("valueReference")
        if vr is None or not vr.strip().isdigit():
            fatal.append(f"variable '{name}' (line {var.sourceline}) has no valid valueReference ('{vr}')")
        tag = var.tag if v3 else next((c.tag for c in var if isinstance(c.tag, str)), "Real")
        causality = var.get("causality", "local")
        variability = var.get("variability")
        legal = _LEGAL.get(causality)
        if legal is not None and variability is not None and variability not in legal:
            new = legal[0]
            if causality in ("input", "output") and tag not in _REAL_TYPES and "discrete" in legal:
                new = "discrete"
            var.set("variability", new)
            if var.get("initial") is not None and causality in ("input",):
                del var.attrib["initial"]
            repairs.append(
                f"variable '{name}' (line {var.sourceline}): causality='{causality}' with variability="
                f"'{variability}' is illegal; read as variability='{new}'"
            )
        holder = var if v3 else next((c for c in var if isinstance(c.tag, str)), None)
        if holder is not None and holder.get("declaredType") and holder.get("declaredType") not in types:
            repairs.append(
                f"variable '{name}': declaredType '{holder.get('declaredType')}' is not defined; ignored"
            )
            del holder.attrib["declaredType"]
    if not v3:
        n = len(variables)
        for u in root.iterfind("ModelStructure/*/Unknown"):
            idx = u.get("index", "")
            if not idx.isdigit() or not 1 <= int(idx) <= n:
                repairs.append(f"ModelStructure lists index '{idx}', which is no variable; dropped")
                u.getparent().remove(u)
                continue
            deps = u.get("dependencies")
            if deps is not None:
                kept = [d for d in deps.split() if d.isdigit() and 1 <= int(d) <= n]
                if len(kept) != len(deps.split()):
                    repairs.append(f"ModelStructure: dependencies of index {idx} name no variable; dropped")
                    u.set("dependencies", " ".join(kept))
                    if u.get("dependenciesKind"):
                        del u.attrib["dependenciesKind"]
        for sv in variables:
            holder = next((c for c in sv if isinstance(c.tag, str)), None)
            der = holder.get("derivative") if holder is not None else None
            if holder is not None and der is not None and (not der.isdigit() or not 1 <= int(der) <= n):
                repairs.append(f"variable '{sv.get('name')}': derivative='{der}' names no variable; dropped")
                del holder.attrib["derivative"]
    if not any(root.find(k) is not None and root.find(k).get("modelIdentifier") for k in
               ("CoSimulation", "ModelExchange")):  # fmt: skip
        fatal.append("no CoSimulation or ModelExchange element with a modelIdentifier")
    if fatal or not repairs:
        what = "; ".join(fatal) if fatal else str(error)
        raise ModelDescriptionError(
            f"The modelDescription.xml of FMU '{path}' cannot be used: {what}. The FMU is malformed in a way "
            "cosim does not work around (running it could address the wrong variables); regenerate it with "
            "its exporting tool or ask its supplier."
        ) from error
    with tempfile.TemporaryDirectory() as tmp:
        fixed = Path(tmp) / "modelDescription.xml"
        fixed.write_bytes(etree.tostring(root, xml_declaration=True, encoding="UTF-8"))
        try:
            md = _fmpy_read(str(fixed), validate=False)
        except Exception as e:
            raise ModelDescriptionError(
                f"The modelDescription.xml of FMU '{path}' cannot be read even after repairing "
                f"{len(repairs)} defect(s) ({repairs[0]}): {e}. Regenerate it with its exporting tool."
            ) from e
    return md, repairs


def _units(md: ModelDescription) -> dict[str, Unit]:
    out = {}
    for u in md.unitDefinitions or []:
        bu = u.baseUnit
        if bu is None:
            continue
        exps = (bu.kg, bu.m, bu.s, bu.A, bu.K, bu.mol, bu.cd, bu.rad)
        out[u.name] = Unit(u.name, tuple(int(e) for e in exps), float(bu.factor), float(bu.offset))
    return out


def _variables(md: ModelDescription) -> list[Variable]:
    out = []
    for v in md.modelVariables:
        dt = v.declaredType
        unit = v.unit or (getattr(dt, "unit", None) if dt is not None else None)
        vmin = v.min if v.min is not None else (getattr(dt, "min", None) if dt else None)
        vmax = v.max if v.max is not None else (getattr(dt, "max", None) if dt else None)
        # an array (FMI 3.0); a dimension sized by another variable is given as -1
        shape = (
            tuple(int(d.start) if d.start is not None else -1 for d in v.dimensions) if v.dimensions else ()
        )
        causality = v.causality or "local"
        if causality == "internal":  # FMI 1.0 name
            causality = "local"
        out.append(
            Variable(
                name=v.name,
                value_reference=int(v.valueReference),
                type=v.type,
                causality=causality,
                variability=v.variability or "continuous",
                initial=v.initial,
                unit=unit,
                min=_num(vmin),
                max=_num(vmax),
                start=None if v.start is None else str(v.start),
                description=v.description,
                shape=shape,
            )
        )
    return out


def _dependencies(md: ModelDescription) -> dict[str, tuple[str, ...] | None]:
    deps: dict[str, tuple[str, ...] | None] = {}
    for u in md.outputs or []:
        if u.variable is None:
            continue
        deps[u.variable.name] = None if u.dependencies is None else tuple(d.name for d in u.dependencies)
    return deps


def load_model(path: str | Path) -> FmuModel:
    """Extract (once per process) and read the FMU at ``path``.

    Raises
    ------
    InputError
        If the file is missing, not a zip or its modelDescription is unreadable.
    FmuLoadError
        If the FMU has neither a co-simulation nor a model-exchange interface.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"The FMU '{p}' does not exist. Check the path (or the SSD's 'source').")
    directory, digest = CACHE.extract(p)
    md, problems = _read(directory, p)
    cs, me = md.coSimulation, md.modelExchange
    if cs is None and me is None:
        raise FmuLoadError(
            f"FMU '{p}' declares neither a co-simulation nor a model-exchange interface in its "
            "modelDescription.xml (scheduled execution only?); cosim cannot run it."
        )
    de = md.defaultExperiment
    variables = _variables(md)
    fmi_version = md.fmiVersion or "2.0"
    n_states, n_z = _me_sizes(md, variables, fmi_version)
    if me is not None:
        if fmi_version.startswith("3"):
            needs_cis = bool(getattr(me, "needsCompletedIntegratorStep", True))
        else:
            needs_cis = not bool(getattr(me, "completedIntegratorStepNotNeeded", False))
    else:
        needs_cis = True
    iface = cs if cs is not None else me
    assert iface is not None
    return FmuModel(
        path=p,
        directory=directory,
        sha256=digest,
        fmi_version=fmi_version,
        model_identifier=iface.modelIdentifier,
        guid=md.guid or "",
        model_name=md.modelName or p.stem,
        variables=variables,
        units=_units(md),
        output_dependencies=_dependencies(md),
        default_step=_num(de.stepSize) if de else None,
        default_start=_num(de.startTime) if de else None,
        default_stop=_num(de.stopTime) if de else None,
        can_handle_variable_step=(
            bool(getattr(cs, "canHandleVariableCommunicationStepSize", False)) if cs is not None else True
        ),
        can_get_set_state=bool(getattr(iface, "canGetAndSetFMUstate", False)),
        can_serialize_state=bool(getattr(iface, "canSerializeFMUstate", False)),
        can_interpolate_inputs=bool(getattr(cs, "canInterpolateInputs", False)) if cs is not None else False,
        max_output_derivative_order=int(getattr(cs, "maxOutputDerivativeOrder", 0) or 0)
        if cs is not None
        else 0,
        generation_tool=md.generationTool,
        description=md,
        validation_problems=problems,
        cs_identifier=cs.modelIdentifier if cs is not None else None,
        me_identifier=me.modelIdentifier if me is not None else None,
        default_tolerance=_num(de.tolerance) if de else None,
        n_states=n_states,
        n_event_indicators=n_z,
        needs_completed_integrator_step=needs_cis,
    )


def _me_sizes(md: ModelDescription, variables: list[Variable], version: str) -> tuple[int, int]:
    """Return the numbers of continuous states and event indicators (FMI 3.0: summed array sizes)."""
    return int(md.numberOfContinuousStates or 0), int(md.numberOfEventIndicators or 0)
