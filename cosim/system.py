"""SystemStructure: an SSD resolved against its FMUs, without instantiating anything.

Components get their FMU metadata, connections become (source variable -> target
variable) pairs with one affine conversion each (units first, then the SSD's
LinearTransformation, as the SSP standard says), traced through the connectors of
nested systems and through signal dictionaries. Every error names the file, the
component and the connector.

The top-level system's own connectors are part of the run: its inputs and parameters
are signals of their own (``SYSTEM.connector``, set by the root level's parameter
bindings, ``--param`` and ``--input``), its outputs are recorded under the system's
name. A connection's direction follows the kinds of its two ends, as SSP says (start
and end carry none), and an element written as ``""`` is the enclosing system.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import InputError, SspError
from .fmi import FmuModel, Variable, load_model
from .osp import is_osp, read_osp
from .replace import Replacement, replacement_model
from .ssp import Component, Connector, ParameterBinding, SystemStructureDescription, read_ssd
from .ssp.model import Connection, System
from .units import IDENTITY, Conversion, UnitRegistry

__all__ = [
    "ComponentInfo",
    "Port",
    "ResolvedConnection",
    "ParameterAssignment",
    "SystemStructure",
    "load_system",
]

log = logging.getLogger(__name__)

_SOURCE_CAUSALITIES = {"output", "calculatedParameter", "local"}
_SINK_CAUSALITIES = {"input", "parameter", "structuralParameter"}


@dataclass(frozen=True)
class Port:
    """A variable of a component (or a connector of the top-level system)."""

    component: str
    variable: Variable

    @property
    def name(self) -> str:
        """``component.variable``."""
        return f"{self.component}.{self.variable.name}"


@dataclass
class ComponentInfo:
    """A component with its FMU, resolved connectors and communication step.

    ``interface`` is how it runs: ``CoSimulation``, or ``ModelExchange`` (integrated by
    cosim between communication points; chosen when the FMU has no co-simulation
    interface or the SSD asks for it with ``implementation="ModelExchange"``).
    """

    name: str
    source: str
    model: FmuModel
    step_size: float | None
    connectors: dict[str, Connector] = field(default_factory=dict)
    units: UnitRegistry = field(default_factory=UnitRegistry)
    interface: str = "CoSimulation"
    tolerance: float | None = None
    isolate: bool = False
    #: an untrusted FMU (``cosim:Component sandbox="true"``): confined by the kernel in its worker
    sandbox: bool = False

    def port(self, name: str) -> Port:
        """Return the port for FMU variable ``name`` (or an array element), naming the component on error."""
        v = self.model.find(name)
        if v is None:
            raise InputError(
                f"Component '{self.name}' (FMU '{self.model.path.name}') has no variable "
                f"'{name}'. `cosim inspect {self.model.path.name}` lists its variables."
            )
        return Port(self.name, v)


@dataclass(frozen=True)
class ResolvedConnection:
    """Source output -> target input, with ``target = a * source + b``."""

    source: Port
    target: Port
    conversion: Conversion = IDENTITY
    #: text describing where the conversion came from, for `inspect` and `validate`
    note: str = ""


@dataclass(frozen=True)
class ParameterAssignment:
    """A value bound to a component variable, and where it came from."""

    port: Port
    value: Any
    origin: str


@dataclass
class SystemStructure:
    """A resolved system: components, connections and parameter assignments.

    ``system_inputs`` are the top-level system's input and parameter connectors (signals
    the run feeds); ``system_outputs`` connect a component output to each of its output
    connectors (recorded as ``SYSTEM.connector``).
    """

    name: str
    path: Path
    components: dict[str, ComponentInfo]
    connections: list[ResolvedConnection]
    parameters: list[ParameterAssignment]
    ssd: SystemStructureDescription | None = None
    problems: list[str] = field(default_factory=list)
    system_name: str = ""
    system_inputs: dict[str, Port] = field(default_factory=dict)
    system_outputs: list[ResolvedConnection] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def shown(self) -> Path:
        """The file the user gave (the .ssp, not its extraction folder)."""
        if self.ssd is not None and self.ssd.source is not None:
            return self.ssd.source
        return self.path

    def component(self, name: str) -> ComponentInfo:
        """Return the component called ``name``."""
        try:
            return self.components[name]
        except KeyError:
            raise InputError(
                f"System '{self.name}' has no component '{name}'; it has: {', '.join(self.components)}."
            ) from None

    def system_port(self, dotted: str) -> Port | None:
        """Return the top-level system connector ``SYSTEM.connector`` (or bare ``connector``)."""
        if not self.system_name:
            return None
        pre = self.system_name + "."
        name = dotted[len(pre) :] if dotted.startswith(pre) else dotted
        p = self.system_inputs.get(name)
        if p is not None:
            return p
        for c in self.system_outputs:
            if c.target.variable.name == name:
                return c.target
        return None

    def port(self, dotted: str) -> Port:
        """Resolve ``component.variable`` (the component name may itself contain dots).

        An exact name always wins: a variable whose own name contains dots or brackets
        (``a.b[1]``) is found as written. The top-level system's connectors are
        ``SYSTEM.connector``.
        """
        parts = dotted.split(".")
        for i in range(len(parts) - 1, 0, -1):
            comp = ".".join(parts[:i])
            if comp in self.components:
                info = self.components[comp]
                var = ".".join(parts[i:])
                if var in info.model.by_name:
                    return Port(comp, info.model.by_name[var])
        sp = self.system_port(dotted) if dotted.startswith(self.system_name + ".") else None
        if sp is not None:
            return sp
        for i in range(len(parts) - 1, 0, -1):
            comp = ".".join(parts[:i])
            if comp in self.components:
                return self.components[comp].port(".".join(parts[i:]))
        sp = self.system_port(dotted)
        if sp is not None:
            return sp
        raise InputError(
            f"'{dotted}' names no component variable of system '{self.name}'; write it as "
            f"component.variable with one of: {', '.join(self.components)}."
        )


# -- building ----------------------------------------------------------------------------


def single_fmu(path: str | Path, name: str | None = None) -> SystemStructure:
    """Wrap one FMU as a system of one component (for ``cosim run MODEL.fmu``)."""
    model = load_model(path)
    cname = name or model.model_name
    info = ComponentInfo(
        cname,
        str(path),
        model,
        model.default_step,
        units=UnitRegistry.of(model.units),
        interface="CoSimulation" if model.has_cs else "ModelExchange",
        tolerance=model.default_tolerance,
    )
    return SystemStructure(cname, Path(path), {cname: info}, [], [])


def load_system(path: str | Path, replace: Mapping[str, Replacement] | None = None) -> SystemStructure:
    """Read an SSP (archive, folder or .ssd) or a single FMU and resolve it.

    ``replace`` puts other FMUs in named components' slots (see :mod:`cosim.replace`).
    """
    p = Path(path)
    if p.suffix.lower() == ".fmu":
        if replace:
            raise InputError(f"--replace needs a system; '{p}' is a single FMU.")
        return single_fmu(p)
    if is_osp(p):
        ssd = read_osp(p)
        if ssd.problems:
            raise SspError(
                f"The OSP system structure '{ssd.path}' cannot be connected "
                f"({len(ssd.problems)} problem(s)): " + "; ".join(ssd.problems)
                + ". `cosim validate` lists every problem of the file and its model descriptions."
            )
        for w in ssd.contract_problems:
            log.warning("%s", w)
    else:
        ssd = read_ssd(p)
    return _Resolver(ssd, ssd.source or p, dict(replace or {})).resolve()


Node = tuple[str, str]  # (owner path, connector): a component, a system or a dictionary


@dataclass
class _Edge:
    source: Node
    connection: Connection
    #: whether start/end were swapped to follow the kinds
    reversed: bool = False


class _Resolver:
    def __init__(
        self, ssd: SystemStructureDescription, shown: Path, replace: dict[str, Replacement] | None = None
    ) -> None:
        self.ssd = ssd
        self.replace = replace or {}
        self.file = str(shown)
        self.components: dict[str, ComponentInfo] = {}
        self.problems: list[str] = []
        self.warnings: list[str] = list(ssd.warnings)
        #: connectors of systems and dictionaries, by node
        self.sys_connectors: dict[Node, Connector] = {}
        #: the kind of node: "component", "system" (nested), "root", "dictionary"
        self.node_kind: dict[str, str] = {}
        #: target node -> its sources
        self.edges: dict[Node, list[_Edge]] = {}
        self.params: list[ParameterAssignment] = []
        root = ssd.system.name or "system"
        self.root_name = root

    def resolve(self) -> SystemStructure:
        self.node_kind[""] = "root"
        self._system(self.ssd.system, "", ())
        unknown = set(self.replace) - set(self.components)
        if unknown:
            raise InputError(
                f"--replace names {', '.join(sorted(unknown))}, which '{self.file}' does not have; "
                f"its components are: {', '.join(self.components)}."
            )
        if self.root_name in self.components:
            self.root_name = f"{self.root_name}_system"
        self.system_inputs = self._system_inputs()
        conns = self._trace()
        outputs = self._system_outputs()
        self._parameters(self.ssd.system, "")
        for w in self.warnings:
            log.warning("%s", w)
        return SystemStructure(
            self.ssd.name,
            self.ssd.path,
            self.components,
            conns,
            self.params,
            self.ssd,
            self.problems,
            self.root_name,
            self.system_inputs,
            outputs,
            self.warnings,
        )

    # components and connectors
    def _system(self, system: System, prefix: str, dictionaries: tuple[tuple[str, str], ...]) -> None:
        sp = prefix[:-1]
        scope = dictionaries + tuple((d.name, f"{sp}#{d.name}") for d in system.dictionaries)
        for d in system.dictionaries:
            key = f"{sp}#{d.name}"
            self.node_kind[key] = "dictionary"
            for e in d.entries:
                self.sys_connectors[(key, e.name)] = e
        for c in system.components:
            self._component(c, prefix)
        for sub in system.systems:
            self.node_kind[prefix + sub.name] = "system"
            self._system(sub, f"{prefix}{sub.name}.", scope)
        for con in system.connectors:
            self.sys_connectors[(sp, con.name)] = con
        refs: dict[str, str] = {}
        for r in system.dictionary_refs:
            found = next((key for name, key in reversed(scope) if name == r.dictionary), None)
            if found is None:
                raise SspError(
                    f"'{self.file}': the SignalDictionaryReference '{r.name}' in system '{system.name}' "
                    f"names dictionary '{r.dictionary}', which neither this system nor an enclosing one "
                    "defines."
                )
            refs[r.name] = found
        for conn in system.connections:
            sc = _indexed(conn.start_connector, conn.start_indices)
            ec = _indexed(conn.end_connector, conn.end_indices)
            start = self._endpoint(conn.start_element, sc, prefix, system, refs)
            end = self._endpoint(conn.end_element, ec, prefix, system, refs)
            rs, re_ = self._role(start, sp), self._role(end, sp)
            if rs == "sink" and re_ == "source":
                start, end = end, start
                swapped = True
            else:
                swapped = False
            self.edges.setdefault(end, []).append(_Edge(start, conn, swapped))

    def _role(self, node: Node, here: str) -> str:
        """Whether a connection end gives ('source') or takes ('sink') the signal."""
        owner, con = node
        kind = self.node_kind.get(owner)
        if owner in self.components:
            info = self.components[owner]
            v = info.model.find(con)
            k = info.connectors.get(con)
            what = v.causality if v is not None else (k.kind if k is not None else "")
            if what in _SOURCE_CAUSALITIES:
                return "source"
            if what in _SINK_CAUSALITIES:
                return "sink"
            return "either"
        k2 = self.sys_connectors.get(node)
        if kind == "dictionary" or k2 is None:
            return "either"
        inside = owner == here  # the system's own connector, seen from inside
        if k2.kind in ("input", "parameter", "structuralParameter"):
            return "source" if inside else "sink"
        if k2.kind in ("output", "calculatedParameter"):
            return "sink" if inside else "source"
        return "either"

    def _component(self, c: Component, prefix: str) -> None:
        name = prefix + c.name
        base = c.base or self.ssd.root
        source = base / c.source
        rep = self.replace.get(name)
        try:
            model = replacement_model(rep, source) if rep is not None else load_model(source)
        except InputError as e:
            raise SspError(
                f"'{self.file}': component '{name}' refers to '{rep.fmu if rep else c.source}', which "
                f"cannot be loaded: {e}"
            ) from e
        interface = _interface(c.implementation, model, name, self.file)
        units = UnitRegistry.of(model.units, self.ssd.units)
        shown = str(rep.fmu) if rep is not None else c.source
        tol = c.tolerance or self.ssd.master.tolerance or model.default_tolerance
        info = ComponentInfo(
            name,
            shown,
            model,
            c.step_size,
            {k.name: k for k in c.connectors},
            units,
            interface,
            tol,
            c.isolate,
            c.sandbox,
        )
        for k in c.connectors:
            v = model.by_name.get(k.name)
            if v is None and rep is not None and k.kind == "input":
                continue  # the replacement ignores this input (validate notes it)
            if v is None:
                self.problems.append(
                    f"component '{name}': connector '{k.name}' declared in the SSD does not "
                    f"exist in FMU '{model.path.name}'"
                )
        if name in self.components:
            raise SspError(f"'{self.file}': two components are called '{name}'.")
        self.components[name] = info
        self.node_kind[name] = "component"

    def _endpoint(
        self, element: str | None, connector: str, prefix: str, system: System, refs: dict[str, str]
    ) -> Node:
        if element is None:
            return (prefix[:-1], connector)
        full = prefix + element
        if full in self.components:
            return (full, connector)
        if any(s.name == element for s in system.systems):
            return (full, connector)
        if element in refs:
            return (refs[element], connector)
        raise SspError(
            f"'{self.file}': a connection in system '{system.name}' refers to element "
            f"'{element}', which does not exist there (connector '{connector}'). Fix the "
            "connection's startElement/endElement (an empty or absent element means the system itself)."
        )

    def _unit_of(self, endpoint: Node) -> tuple[str | None, UnitRegistry]:
        comp, con = endpoint
        if comp in self.components:
            info = self.components[comp]
            k = info.connectors.get(con)
            v = info.model.by_name.get(con)
            unit = (k.unit if k is not None and k.unit else None) or (v.unit if v else None)
            return unit, info.units
        k2 = self.sys_connectors.get(endpoint)
        return (k2.unit if k2 else None), UnitRegistry.of(self.ssd.units)

    def _port(self, endpoint: Node) -> Port:
        comp, con = endpoint
        if comp not in self.components:
            p = self.system_inputs.get(con) if comp == "" else None
            if p is None:
                raise SspError(f"'{self.file}': '{comp}.{con}' is not a component variable.")
            return p
        info = self.components[comp]
        v = info.model.find(con)
        if v is None:
            raise SspError(
                f"'{self.file}': a connection uses '{comp}.{con}', but FMU "
                f"'{info.model.path.name}' of component '{comp}' has no variable '{con}' "
                "(dangling connection). Fix the connector name or remove the connection."
            )
        return Port(comp, v)

    def _var_to_connector(self, endpoint: Node, into: bool) -> Conversion:
        """Conversion between an FMU variable's unit and its SSD connector's unit."""
        comp, con = endpoint
        info = self.components.get(comp)
        if info is None:
            return IDENTITY
        k = info.connectors.get(con)
        v = info.model.by_name.get(con)
        if k is None or not k.unit or v is None or not v.unit or k.unit == v.unit:
            return IDENTITY
        src, dst = (k.unit, v.unit) if into else (v.unit, k.unit)
        conv = info.units.conversion(src, dst)
        if conv is None:
            if info.units.lookup(src) is None or info.units.lookup(dst) is None:
                self.warnings.append(
                    f"'{self.file}': connector '{comp}.{con}' is declared in '{k.unit}' and the FMU variable "
                    f"in '{v.unit}'; one of them is not defined, so values pass unconverted"
                )
                return IDENTITY
            raise SspError(
                f"'{self.file}': connector '{comp}.{con}' is declared in '{k.unit}' but the FMU "
                f"variable is in '{v.unit}', and these units do not convert."
            )
        return conv

    def _system_inputs(self) -> dict[str, Port]:
        """Return the top-level system's input and parameter connectors, as signals of their own."""
        out: dict[str, Port] = {}
        for k in self.ssd.system.connectors:
            if k.kind not in ("input", "parameter", "structuralParameter", "inout"):
                continue
            if k.type not in ("Real", "Integer", "Boolean"):
                self.warnings.append(
                    f"'{self.file}': system connector '{k.name}' is of type {k.type}; cosim feeds Real, "
                    "Integer and Boolean system connectors only, so it is left out"
                )
                continue
            causality = "parameter" if k.kind in ("parameter", "structuralParameter") else "input"
            var = Variable(
                name=k.name,
                value_reference=-1,
                type=k.type,
                causality=causality,
                variability="tunable" if causality == "parameter" else "continuous",
                unit=k.unit,
                start="0",
                description=f"connector of system '{self.ssd.system.name}'",
            )
            out[k.name] = Port(self.root_name, var)
        return out

    def _trace(self) -> list[ResolvedConnection]:
        out = []
        for end, sources in self.edges.items():
            if end[0] not in self.components:
                continue  # ends at a system or dictionary connector: reached by tracing from FMU inputs
            if end[0] in self.replace and end[1] not in self.components[end[0]].model.by_name:
                log.info("%s.%s: the replacement FMU has no such input; the signal is dropped", *end)
                continue
            if len(sources) > 1:
                names = ", ".join(f"{_show(s.source)}" for s in sources)
                raise SspError(
                    f"'{self.file}': input '{end[0]}.{end[1]}' has {len(sources)} sources "
                    f"({names}); an input takes exactly one."
                )
            resolved = self._chain(end, sources[0])
            if resolved is not None:
                out.append(resolved)
        out.sort(key=lambda c: (c.target.component, c.target.variable.name))
        return out

    def _system_outputs(self) -> list[ResolvedConnection]:
        """Connect each top-level output connector to the component output that feeds it."""
        out = []
        for k in self.ssd.system.connectors:
            if k.kind not in ("output", "calculatedParameter", "inout"):
                continue
            node = ("", k.name)
            sources = self.edges.get(node)
            if not sources:
                if k.kind != "inout":
                    self.warnings.append(f"'{self.file}': system output '{k.name}' is connected to nothing")
                continue
            if k.type not in ("Real", "Integer", "Boolean"):
                continue
            var = Variable(
                name=k.name,
                value_reference=-1,
                type=k.type,
                causality="output",
                variability="continuous" if k.type == "Real" else "discrete",
                unit=k.unit,
                description=f"connector of system '{self.ssd.system.name}'",
            )
            res = self._chain(node, sources[0], Port(self.root_name, var))
            if res is not None:
                out.append(res)
        return out

    def _chain(self, end: Node, first: _Edge, target: Port | None = None) -> ResolvedConnection | None:
        target = target or self._port(end)
        chain: list[Conversion] = [self._var_to_connector(end, into=True)]  # applied last
        cur_end, edge = end, first
        seen = {end}
        notes = []
        while True:
            src = edge.source
            step = self._connection_conversion(src, cur_end, edge.connection)
            chain.append(step)
            if not step.is_identity:
                notes.append(str(step))
            if src[0] in self.components:
                break
            if src[0] == "" and src[1] in self.system_inputs:
                break  # a top-level input or parameter connector: a signal of its own
            nxt = self.edges.get(src)
            if not nxt or src in seen:
                self.warnings.append(
                    f"'{self.file}': input '{_show(end)}' is connected to '{_show(src)}', which has no "
                    "source in the system; the input keeps its start value"
                )
                return None
            if len(nxt) > 1:
                raise SspError(
                    f"'{self.file}': connector '{_show(src)}' has {len(nxt)} sources "
                    f"({', '.join(_show(e.source) for e in nxt)}); it takes exactly one."
                )
            seen.add(src)
            cur_end, edge = src, nxt[0]
        chain.append(self._var_to_connector(src, into=False))
        total = IDENTITY
        for c in reversed(chain):
            total = total.then(c)
        source = self._port(src)
        return ResolvedConnection(source, target, total, "; ".join(notes))

    def _connection_conversion(self, src: Node, end: Node, conn: Connection) -> Conversion:
        su, sreg = self._unit_of(src)
        tu, treg = self._unit_of(end)
        conv = IDENTITY
        if not conn.suppress_unit_conversion:
            reg = UnitRegistry.of(treg.units, sreg.units)
            c = reg.conversion(su, tu)
            if c is None:
                if reg.lookup(su) is None or reg.lookup(tu) is None:
                    self.warnings.append(
                        f"'{self.file}': connection {_show(src)} -> {_show(end)} joins unit '{su}' to "
                        f"'{tu}', and one of them is not defined (no Unit element, not a standard unit); "
                        "values pass unconverted"
                    )
                    c = IDENTITY
                else:
                    raise SspError(
                        f"'{self.file}': connection {_show(src)} -> {_show(end)} joins "
                        f"unit '{su}' to unit '{tu}', which do not convert (different dimensions). "
                        'Fix the units, or set suppressUnitConversion="true" with a '
                        "LinearTransformation if the values really map."
                    )
            conv = c
        if conn.transformation is not None:
            conv = conv.then(Conversion(conn.transformation.factor, conn.transformation.offset))
        return conv

    # parameters
    def _parameters(self, system: System, prefix: str) -> None:
        # inner levels first, so that outer (higher-level) bindings override them
        for sub in system.systems:
            self._parameters(sub, f"{prefix}{sub.name}.")
        for c in system.components:
            for b in c.bindings:
                self._bind(b, prefix + c.name, prefix + c.name + ".")
        for b in system.bindings:
            self._bind(b, None, prefix)

    def _bind(self, b: ParameterBinding, component: str | None, prefix: str) -> None:
        """Apply one binding: prefix, then mapping (only mapped values once one is attached)."""
        targets: dict[str, list[tuple[str, Any]]] = {}
        for m in b.mapping:
            targets.setdefault(m.source, []).append((m.target, m.transformation))
        unmapped = []
        for p in b.parameters:
            name = b.prefix + p.name
            if b.mapped:
                dests = targets.get(name) or targets.get(p.name)
                if not dests:
                    unmapped.append(name)
                    continue
            else:
                dests = [(name, None)]
            for dest, tr in dests:
                value = p.value
                if tr is not None and isinstance(value, float):
                    value = tr.factor * value + tr.offset
                self._assign(b, p, prefix + dest, value, component is not None)
        if unmapped:
            self.warnings.append(
                f"'{b.file}': {len(unmapped)} parameter(s) have no entry in the attached mapping and are not "
                f"applied (SSP: a mapping applies only what it maps), e.g. '{unmapped[0]}'"
            )

    def _assign(self, b: ParameterBinding, p: Any, dotted: str, value: Any, on_component: bool) -> None:
        ports = self._resolve_param(dotted)
        if not ports:
            msg = f"parameter '{p.name}' in '{b.file}': '{dotted}' names no variable of the system"
            if on_component:
                self.problems.append(msg)
            else:
                self.warnings.append(msg + "; ignored (SSP: unknown names are ignored)")
            return
        for port in ports:
            v = value
            if p.unit and port.variable.unit and isinstance(v, float):
                info = self.components.get(port.component)
                reg = UnitRegistry.of(info.units.units if info else {}, self.ssd.units, b.units)
                conv = reg.conversion(p.unit, port.variable.unit)
                if conv is None:
                    self.problems.append(
                        f"parameter '{p.name}' in '{b.file}' is given in '{p.unit}', which does "
                        f"not convert to '{port.variable.unit}' of {port.name}"
                    )
                    continue
                v = conv(v)
            if isinstance(v, str) and port.variable.signal_type == "Integer":
                v = self._enumeration_value(port, v, b.file)
                if v is None:
                    continue
            self.params.append(ParameterAssignment(port, v, b.file))

    def _enumeration_value(self, port: Port, item: str, file: str) -> int | None:
        info = self.components.get(port.component)
        items = info.model.enumeration_items(port.variable.name) if info else {}
        if item in items:
            return items[item]
        self.problems.append(
            f"parameter '{port.name}' in '{file}': '{item}' is not an item of its enumeration "
            f"({', '.join(items) or 'no items declared'})"
        )
        return None

    def _resolve_param(self, dotted: str) -> list[Port]:
        """Every variable a binding name reaches (SSP: equal names receive the value on all matches)."""
        out = []
        if dotted in self.system_inputs:
            out.append(self.system_inputs[dotted])
        parts = dotted.split(".")
        for i in range(len(parts) - 1, 0, -1):
            comp = ".".join(parts[:i])
            info = self.components.get(comp)
            if info is None:
                continue
            var = ".".join(parts[i:])
            v = info.model.by_name.get(var)
            if v is not None:
                out.append(Port(comp, v))
        return out


def _interface(implementation: str, model: FmuModel, name: str, file: str) -> str:
    """Choose how a component runs from the SSD's ``implementation`` and what the FMU has."""
    if implementation == "ModelExchange":
        if not model.has_me:
            raise SspError(
                f"'{file}': component '{name}' asks for implementation=\"ModelExchange\", but FMU "
                f"'{model.path.name}' has no model-exchange interface. Remove the attribute or use "
                "another FMU."
            )
        return "ModelExchange"
    if implementation == "CoSimulation" and not model.has_cs:
        raise SspError(
            f"'{file}': component '{name}' asks for implementation=\"CoSimulation\", but FMU "
            f"'{model.path.name}' is model exchange only. Set implementation=\"any\" (or remove it) to "
            "let cosim integrate it."
        )
    return "CoSimulation" if model.has_cs else "ModelExchange"


def _indexed(connector: str, indices: tuple[int, ...]) -> str:
    """Name one element of an array connector, as an SSP 2.0 connection's indices select it."""
    return f"{connector}[{','.join(map(str, indices))}]" if indices else connector


def _show(node: Node) -> str:
    owner, con = node
    if "#" in owner:
        return f"{owner.split('#', 1)[1]}.{con} (signal dictionary)"
    return f"{owner}.{con}" if owner else con
