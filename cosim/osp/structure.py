"""OSP's system structure (``OspSystemStructure.xml``, libcosim's own system file), read as an SSD.

The file names simulators (FMUs, with a step size and initial values), libcosim's functions
(LinearTransformation, Sum, VectorSum) and connections of variables, of variable groups
(declared in each FMU's OSP-IS model description, :mod:`cosim.osp.model_description`) and
of function signals; the base step, the start and end times and the algorithm. It is read
into the same :class:`~cosim.ssp.model.SystemStructureDescription` an SSD is, so that
everything downstream (resolution, validation, running) is shared:

- a simulator becomes a component (its source relative to the file, its ``stepSize``, its
  initial values a parameter binding);
- a variable connection runs from the end whose FMU variable is an output (or calculated
  parameter) to the other, as libcosim decides;
- a group connection pairs nested groups by position, then variables by position (as
  libcosim does); its kinds, sizes, causalities, units and axes are checked
  (:mod:`cosim.osp.check`);
- each function is a small FMU of cosim's (:mod:`cosim.osp.functions`);
- ``fixedStep`` runs under cosim's fixed-step Gauss–Seidel master (libcosim's is Jacobi:
  ``--algorithm jacobi`` gives its scheme, a function then taking a step); ``ecco`` runs under
  cosim's adaptive master with the EccoConfiguration's tolerances and step bounds (ECCO's
  own power-bond controller is not implemented: the run says so).

The MSMI namespace ``http://opensimulationplatform.com/MSMI/OSPSystemStructure`` is read in
its versions 0.1 and 0.2.0, and the older form of the demo cases (``VariableConnections``
of ``ScalarConnection``s with ``Source``/``Target``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from ..coupling import Coupling
from ..errors import InputError, SspError
from ..fmi import FmuModel, load_model
from ..ssp.model import (
    Component,
    Connection,
    DefaultExperiment,
    MasterSettings,
    ParameterBinding,
    ParameterValue,
    System,
    SystemStructureDescription,
)
from ..ssp.xml import local, parse_xml
from .check import GroupChecker
from .functions import FUNCTION_TYPE, function_fmu
from .model_description import OspGroup, OspModelDescription, find_model_description

__all__ = ["OSP_NS", "is_osp", "read_osp", "osp_file"]

OSP_NS = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"
_ORDER = ("StartTime", "EndTime", "BaseStepSize", "Algorithm", "Simulators", "Clocks", "Functions",
          "Connections", "EccoConfiguration")  # fmt: skip
_OLD = {"PlugSocketConnections", "BondConnections", "VariableConnections"}


def osp_file(path: str | Path) -> Path | None:
    """Return the OSP system structure ``path`` names (a file, or a folder holding one), else None."""
    p = Path(path)
    if p.is_dir():
        f = p / "OspSystemStructure.xml"
        return f if f.is_file() and not (p / "SystemStructure.ssd").is_file() else None
    if p.suffix.lower() == ".xml" and p.is_file():
        try:
            head = p.read_bytes()[:4096]
        except OSError:
            return None
        return p if b"OspSystemStructure" in head else None
    return None


def is_osp(path: str | Path) -> bool:
    """Whether ``path`` is an OSP system structure (or a folder of one)."""
    return osp_file(path) is not None


@dataclass
class _Endpoint:
    simulator: str
    name: str
    line: int


@dataclass
class _Reading:
    """What the file says, before it becomes an SSD."""

    path: Path
    problems: list[str] = field(default_factory=list)
    schema: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    contract: list[str] = field(default_factory=list)
    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    models: dict[str, FmuModel] = field(default_factory=dict)
    descriptions: dict[str, OspModelDescription | None] = field(default_factory=dict)


def read_osp(path: str | Path) -> SystemStructureDescription:
    """Read an OSP system structure into an SSD model.

    What cannot be connected (an undefined group, groups of other sizes, a variable the FMU
    lacks, two outputs) is in the result's ``problems`` (all of them, each naming the file,
    the line, the simulator and the group); departures from the schema in
    ``schema_problems`` (warnings; errors with ``--strict``).
    """
    f = osp_file(path)
    if f is None:
        raise SspError(
            f"'{path}' is not an OSP system structure (OspSystemStructure.xml, or a folder with one)."
        )
    root = parse_xml(f.read_bytes(), f, SspError)
    if local(root.tag) != "OspSystemStructure":
        raise SspError(f"'{f}' is not an OSP system structure: its root element is '{local(root.tag)}'.")
    r = _Reading(f)
    _schema(root, r)
    start = _number(root, "StartTime", r) or 0.0
    end = _number(root, "EndTime", r)
    base = _number(root, "BaseStepSize", r)
    algo_el = _child(root, "Algorithm")
    algorithm = (algo_el.text or "").strip() if algo_el is not None else "fixedStep"
    _simulators(root, r)
    functions = _functions(root, r)
    _connections(root, r, functions)
    algo, coupling = _algorithm(algorithm, root, r, base)
    master = MasterSettings(base_step=base, algorithm=algo, coupling=coupling)
    system = System(
        name=f.parent.name or "osp", components=tuple(r.components), connections=tuple(r.connections)
    )
    return SystemStructureDescription(
        name=f.parent.name or "osp",
        version="OSP",
        system=system,
        path=f,
        root=f.parent,
        default_experiment=DefaultExperiment(start, end),
        master=master,
        schema_problems=tuple(r.schema),
        warnings=tuple(r.warnings),
        source=Path(path),
        problems=tuple(r.problems),
        contract_problems=tuple(r.contract),
    )


def _child(el: etree._Element, name: str) -> etree._Element | None:
    return next((c for c in el if isinstance(c.tag, str) and local(c.tag) == name), None)


def _children(el: etree._Element | None, name: str | None = None) -> list[etree._Element]:
    if el is None:
        return []
    return [c for c in el if isinstance(c.tag, str) and (name is None or local(c.tag) == name)]


def _number(root: etree._Element, name: str, r: _Reading) -> float | None:
    el = _child(root, name)
    if el is None:
        return None
    try:
        return float((el.text or "").strip())
    except ValueError:
        r.problems.append(f"{r.path}:{el.sourceline}: <{name}> is '{el.text}', not a number")
        return None


def _schema(root: etree._Element, r: _Reading) -> None:
    """Check the file against the shape of libcosim's schema (0.1 and 0.2.0)."""
    ns = etree.QName(root).namespace or ""
    if ns != OSP_NS:
        r.schema.append(f"the root's namespace is '{ns}', not '{OSP_NS}'")
    version = root.get("version")
    if version is None:
        r.schema.append('the root has no version attribute (libcosim requires version="0.1")')
    elif version not in ("0.1", "0.2.0"):
        r.schema.append(f"version '{version}' is neither 0.1 nor 0.2.0")
    names = [local(c.tag) for c in _children(root)]
    known = [n for n in names if n in _ORDER]
    if known != sorted(known, key=_ORDER.index):
        r.schema.append(
            f"the elements are in the order {', '.join(known)}; the schema's is {', '.join(_ORDER)}"
        )
    for n in names:
        if n in _OLD:
            r.schema.append(f"<{n}> is of an older MSMI format that libcosim no longer reads")
        elif n not in _ORDER:
            r.schema.append(f"<{n}> is not an element of the OSP system structure")
    if "Simulators" not in names:
        r.problems.append(f"{r.path}: no <Simulators>: the system has no simulator")
    if "Clocks" in names:
        r.warnings.append(f"{r.path}: <Clocks> (FMI 3.0 clocks) are not supported by cosim; they are ignored")


def _simulators(root: etree._Element, r: _Reading) -> None:
    for el in _children(_child(root, "Simulators"), "Simulator"):
        name, source = el.get("name"), el.get("source")
        if not name or not source:
            r.problems.append(f"{r.path}:{el.sourceline}: a Simulator needs a name and a source")
            continue
        if "://" in source and not source.startswith("file:"):
            r.problems.append(
                f"{r.path}:{el.sourceline}: simulator '{name}' comes from '{source}' (a proxy or a "
                "remote FMU); cosim loads FMU files only, and runs one in a process of its own with --isolate"
            )
            continue
        src = source[len("file:") :].lstrip("/") if source.startswith("file:") else source
        step = el.get("stepSize")
        values = []
        for iv in _children(_child(el, "InitialValues"), "InitialValue"):
            typed = _children(iv)
            if not typed or typed[0].get("value") is None:
                r.schema.append(
                    f"line {iv.sourceline}: InitialValue '{iv.get('variable')}' has no typed value"
                )
                continue
            kind = local(typed[0].tag)
            values.append(
                ParameterValue(
                    iv.get("variable", ""), _ssv_type(kind), _value(kind, typed[0].get("value", ""))
                )
            )
        bindings = (ParameterBinding(file="", parameters=tuple(values)),) if values else ()
        try:
            stepsize = float(step) if step else None
        except ValueError:
            r.problems.append(
                f"{r.path}:{el.sourceline}: simulator '{name}' has stepSize '{step}', not a number"
            )
            stepsize = None
        comp = Component(name=name, source=src, step_size=stepsize, bindings=bindings, base=r.path.parent)
        r.components.append(comp)
        try:
            model = load_model(r.path.parent / src)
        except InputError as e:
            r.problems.append(f"{r.path}:{el.sourceline}: simulator '{name}': {e}")
            continue
        r.models[name] = model
        try:
            r.descriptions[name] = find_model_description(
                r.path.parent / src, model.model_name, r.path.parent
            )
        except InputError as e:
            r.problems.append(f"simulator '{name}': {e}")
            r.descriptions[name] = None


def _ssv_type(kind: str) -> str:
    if kind in ("Real", "Float64", "Float32"):
        return "Real"
    if kind in ("Boolean", "String", "Enumeration"):
        return "Integer" if kind == "Enumeration" else kind
    return "Integer"


def _value(kind: str, text: str) -> float | int | bool | str:
    t = _ssv_type(kind)
    if t == "Real":
        return float(text)
    if t == "Boolean":
        return text.strip().lower() in ("true", "1")
    if t == "String":
        return text
    return int(float(text))


@dataclass
class _Function:
    kind: str
    name: str
    inputs: int
    dimension: int
    factor: float = 1.0
    offset: float = 0.0


def _functions(root: etree._Element, r: _Reading) -> dict[str, _Function]:
    out: dict[str, _Function] = {}
    for el in _children(_child(root, "Functions")):
        kind, name = local(el.tag), el.get("name", "")
        try:
            if kind == "LinearTransformation":
                fn = _Function(kind, name, 1, 1, float(el.get("factor", "1")), float(el.get("offset", "0")))
            elif kind == "Sum":
                fn = _Function(kind, name, int(el.get("inputCount", "0")), 1)
            elif kind == "VectorSum":
                fn = _Function(kind, name, int(el.get("inputCount", "0")), int(el.get("dimension", "0")))
            else:
                r.problems.append(f'{r.path}:{el.sourceline}: unknown function <{kind} name="{name}">')
                continue
        except ValueError as e:
            r.problems.append(f"{r.path}:{el.sourceline}: function '{name}': {e}")
            continue
        if fn.inputs < 1 or fn.dimension < 1:
            r.problems.append(
                f"{r.path}:{el.sourceline}: function '{name}' needs inputCount (and dimension) >= 1"
            )
            continue
        if name in out or name in r.models:
            r.problems.append(f"{r.path}:{el.sourceline}: the name '{name}' is used twice")
        out[name] = fn
        fmu = function_fmu(fn.kind, fn.inputs, fn.dimension, fn.factor, fn.offset)
        r.components.append(Component(name=name, source=str(fmu), type=FUNCTION_TYPE, base=fmu.parent))
        r.models[name] = load_model(fmu)
        r.descriptions[name] = None
    return out


def _connections(root: etree._Element, r: _Reading, functions: dict[str, _Function]) -> None:
    checker = GroupChecker(r.path, r.models, r.descriptions, r.problems, r.contract)
    conns = _child(root, "Connections")
    for el in _children(conns):
        kind = local(el.tag)
        if kind == "VariableConnection":
            ends = [_end(v) for v in _children(el, "Variable")]
            if len(ends) != 2:
                r.problems.append(f"{r.path}:{el.sourceline}: a VariableConnection needs two Variables")
                continue
            pair = checker.variables(
                ends[0].simulator, ends[0].name, ends[1].simulator, ends[1].name, el.sourceline
            )
            if pair:
                r.connections.append(_connection(*pair))
        elif kind == "VariableGroupConnection":
            ends = [_end(v) for v in _children(el, "VariableGroup")]
            if len(ends) != 2:
                r.problems.append(
                    f"{r.path}:{el.sourceline}: a VariableGroupConnection needs two VariableGroups"
                )
                continue
            for pair in checker.groups(ends[0], ends[1], el.sourceline):
                r.connections.append(_connection(*pair))
        elif kind in ("SignalConnection", "SignalGroupConnection"):
            _signal(el, kind, r, checker, functions)
        else:
            r.schema.append(f"line {el.sourceline}: <{kind}> is not a connection of the OSP system structure")
    for el in _children(_child(root, "VariableConnections"), "ScalarConnection"):  # the older form
        src, dst = _child(el, "Source"), _child(el, "Target")
        if src is None or dst is None:
            r.problems.append(f"{r.path}:{el.sourceline}: a ScalarConnection needs a Source and a Target")
            continue
        pair = checker.variables(src.get("simulator", ""), src.get("endpoint", ""), dst.get("simulator", ""),
                                 dst.get("endpoint", ""), el.sourceline)  # fmt: skip
        if pair:
            r.connections.append(_connection(*pair))


def _end(el: etree._Element) -> _Endpoint:
    return _Endpoint(el.get("simulator", ""), el.get("name", ""), el.sourceline or 0)


def _connection(src: str, src_var: str, dst: str, dst_var: str) -> Connection:
    # libcosim applies no unit conversion: the connection is as written
    return Connection(src, src_var, dst, dst_var, suppress_unit_conversion=True)


def _signal(
    el: etree._Element, kind: str, r: _Reading, checker: GroupChecker, functions: dict[str, _Function]
) -> None:
    """Connect a function's signal (group) to or from a variable (group)."""
    group = kind == "SignalGroupConnection"
    sig = _child(el, "SignalGroup" if group else "Signal")
    var = _child(el, "VariableGroup" if group else "Variable")
    if sig is None or var is None:
        want = ("SignalGroup", "VariableGroup") if group else ("Signal", "Variable")
        r.problems.append(f"{r.path}:{el.sourceline}: a {kind} needs a {want[0]} and a {want[1]}")
        return
    fname, sname = sig.get("function", ""), sig.get("name", "")
    fn = functions.get(fname)
    if fn is None:
        r.problems.append(f"{r.path}:{sig.sourceline}: no function '{fname}' is declared")
        return
    simulator, vname = var.get("simulator", ""), var.get("name", "")
    if not group:
        pair = checker.variables(simulator, vname, fname, sname, el.sourceline)
        if pair:
            r.connections.append(_connection(*pair))
        return
    if sname != "out" and not (sname.startswith("in[") and sname.endswith("]")):
        r.problems.append(f"{r.path}:{sig.sourceline}: function '{fname}' has no signal group '{sname}'")
        return
    signals = [f"{sname}[{j}]" for j in range(fn.dimension)]
    g = checker.group(simulator, vname, el.sourceline)
    if g is None:
        return
    variables = [v.ref for v in g.flatten()]
    if len(variables) != len(signals):
        r.problems.append(
            f"{r.path}:{el.sourceline}: group '{vname}' of '{simulator}' has {len(variables)} variables, "
            f"signal group '{sname}' of function '{fname}' {len(signals)} (its dimension)"
        )
        return
    for v, s in zip(variables, signals, strict=True):
        pair = checker.variables(simulator, v, fname, s, el.sourceline)
        if pair:
            r.connections.append(_connection(*pair))


def _algorithm(
    name: str, root: etree._Element, r: _Reading, base: float | None
) -> tuple[str, Coupling | None]:
    if name in ("", "fixedStep"):
        return "gauss-seidel", None
    if name == "ecco":
        ecco = _child(root, "EccoConfiguration")
        c = Coupling()
        if ecco is not None:

            def val(tag: str) -> float | None:
                e = _child(ecco, tag)
                try:
                    return float((e.text or "").strip()) if e is not None else None
                except ValueError:
                    return None

            c.step_rtol, c.step_atol = val("RelativeTolerance"), val("AbsoluteTolerance")
            c.min_step, c.max_step = val("MinimumStepSize"), val("MaximumStepSize")
        r.warnings.append(
            f"{r.path}: the algorithm is ECCO; cosim runs it under its adaptive master (docs/algorithms.md) "
            "with the EccoConfiguration's tolerances and step bounds: ECCO's own power-bond "
            "controller is not implemented"
        )
        return "adaptive", c
    r.problems.append(f"{r.path}: unknown algorithm '{name}' (libcosim knows fixedStep and ecco)")
    return "jacobi", None


_ = OspGroup
