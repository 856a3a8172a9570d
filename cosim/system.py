"""SystemStructure: an SSD resolved against its FMUs, without instantiating anything.

Components get their FMU metadata, connections become (source variable -> target
variable) pairs with one affine conversion each (units first, then the SSD's
LinearTransformation, as the SSP standard says), traced through the connectors of
nested systems. Every error names the file, the component and the connector.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from .errors import InputError, SspError
from .fmi import FmuModel, Variable, load_model
from .replace import Replacement, replacement_model
from .ssp import Component, Connector, ParameterBinding, SystemStructureDescription, read_ssd
from .ssp.model import System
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


@dataclass(frozen=True)
class Port:
    """A variable of a component."""

    component: str
    variable: Variable

    @property
    def name(self) -> str:
        """``component.variable``."""
        return f"{self.component}.{self.variable.name}"


@dataclass
class ComponentInfo:
    """A component with its FMU, resolved connectors and communication step."""

    name: str
    source: str
    model: FmuModel
    step_size: float | None
    connectors: dict[str, Connector] = field(default_factory=dict)
    units: UnitRegistry = field(default_factory=UnitRegistry)

    def port(self, name: str) -> Port:
        """Return the port for FMU variable ``name``, naming the component on error."""
        v = self.model.by_name.get(name)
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
    value: float | int | bool | str
    origin: str


@dataclass
class SystemStructure:
    """A resolved system: components, connections and parameter assignments."""

    name: str
    path: Path
    components: dict[str, ComponentInfo]
    connections: list[ResolvedConnection]
    parameters: list[ParameterAssignment]
    ssd: SystemStructureDescription | None = None
    problems: list[str] = field(default_factory=list)

    def component(self, name: str) -> ComponentInfo:
        """Return the component called ``name``."""
        try:
            return self.components[name]
        except KeyError:
            raise InputError(
                f"System '{self.name}' has no component '{name}'; it has: {', '.join(self.components)}."
            ) from None

    def port(self, dotted: str) -> Port:
        """Resolve ``component.variable`` (the component name may itself contain dots)."""
        parts = dotted.split(".")
        for i in range(len(parts) - 1, 0, -1):
            comp = ".".join(parts[:i])
            if comp in self.components:
                return self.components[comp].port(".".join(parts[i:]))
        raise InputError(
            f"'{dotted}' names no component variable of system '{self.name}'; write it as "
            f"component.variable with one of: {', '.join(self.components)}."
        )


# -- building ----------------------------------------------------------------------------


def single_fmu(path: str | Path, name: str | None = None) -> SystemStructure:
    """Wrap one FMU as a system of one component (for ``cosim run MODEL.fmu``)."""
    model = load_model(path)
    cname = name or model.model_name
    info = ComponentInfo(cname, str(path), model, model.default_step, units=UnitRegistry.of(model.units))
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
    ssd = read_ssd(p)
    return _Resolver(ssd, p, dict(replace or {})).resolve()


class _Resolver:
    def __init__(
        self, ssd: SystemStructureDescription, shown: Path, replace: dict[str, Replacement] | None = None
    ) -> None:
        self.ssd = ssd
        self.replace = replace or {}
        self.file = str(shown)
        self.components: dict[str, ComponentInfo] = {}
        self.problems: list[str] = []
        #: endpoint -> (unit, kind) for system connectors, keyed by (system path, connector)
        self.sys_connectors: dict[tuple[str, str], Connector] = {}
        #: edges: target endpoint -> list of (source endpoint, connection)
        self.edges: dict[tuple[str, str], list[tuple[tuple[str, str], object]]] = {}
        self.params: list[ParameterAssignment] = []

    def resolve(self) -> SystemStructure:
        self._system(self.ssd.system, "")
        unknown = set(self.replace) - set(self.components)
        if unknown:
            raise InputError(
                f"--replace names {', '.join(sorted(unknown))}, which '{self.file}' does not have; "
                f"its components are: {', '.join(self.components)}."
            )
        conns = self._trace()
        self._parameters(self.ssd.system, "")
        return SystemStructure(
            self.ssd.name, self.ssd.path, self.components, conns, self.params, self.ssd, self.problems
        )

    # components and connectors
    def _system(self, system: System, prefix: str) -> None:
        for c in system.components:
            self._component(c, prefix)
        for sub in system.systems:
            self._system(sub, f"{prefix}{sub.name}.")
        sp = prefix[:-1]
        for con in system.connectors:
            self.sys_connectors[(sp, con.name)] = con
        for conn in system.connections:
            start = self._endpoint(conn.start_element, conn.start_connector, prefix, system)
            end = self._endpoint(conn.end_element, conn.end_connector, prefix, system)
            self.edges.setdefault(end, []).append((start, conn))

    def _component(self, c: Component, prefix: str) -> None:
        name = prefix + c.name
        source = self.ssd.root / c.source
        rep = self.replace.get(name)
        try:
            model = replacement_model(rep) if rep is not None else load_model(source)
        except InputError as e:
            raise SspError(
                f"'{self.file}': component '{name}' refers to '{rep.fmu if rep else c.source}', which "
                f"cannot be loaded: {e}"
            ) from e
        units = UnitRegistry.of(model.units, self.ssd.units)
        shown = str(rep.fmu) if rep is not None else c.source
        info = ComponentInfo(name, shown, model, c.step_size, {k.name: k for k in c.connectors}, units)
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

    def _endpoint(self, element: str | None, connector: str, prefix: str, system: System) -> tuple[str, str]:
        if element is None:
            return (prefix[:-1], connector)
        full = prefix + element
        if full in self.components:
            return (full, connector)
        if any(s.name == element for s in system.systems):
            return (full, connector)
        raise SspError(
            f"'{self.file}': a connection in system '{system.name}' refers to element "
            f"'{element}', which does not exist there (connector '{connector}'). Fix the "
            "connection's startElement/endElement."
        )

    def _unit_of(self, endpoint: tuple[str, str]) -> tuple[str | None, UnitRegistry]:
        comp, con = endpoint
        if comp in self.components:
            info = self.components[comp]
            k = info.connectors.get(con)
            v = info.model.by_name.get(con)
            unit = (k.unit if k is not None and k.unit else None) or (v.unit if v else None)
            return unit, info.units
        k2 = self.sys_connectors.get(endpoint)
        return (k2.unit if k2 else None), UnitRegistry.of(self.ssd.units)

    def _port(self, endpoint: tuple[str, str]) -> Port:
        comp, con = endpoint
        info = self.components[comp]
        v = info.model.by_name.get(con)
        if v is None:
            raise SspError(
                f"'{self.file}': a connection uses '{comp}.{con}', but FMU "
                f"'{info.model.path.name}' of component '{comp}' has no variable '{con}' "
                "(dangling connection). Fix the connector name or remove the connection."
            )
        return Port(comp, v)

    def _var_to_connector(self, endpoint: tuple[str, str], into: bool) -> Conversion:
        """Conversion between an FMU variable's unit and its SSD connector's unit."""
        comp, con = endpoint
        info = self.components[comp]
        k = info.connectors.get(con)
        v = info.model.by_name.get(con)
        if k is None or not k.unit or v is None or not v.unit or k.unit == v.unit:
            return IDENTITY
        src, dst = (k.unit, v.unit) if into else (v.unit, k.unit)
        conv = info.units.conversion(src, dst)
        if conv is None:
            raise SspError(
                f"'{self.file}': connector '{comp}.{con}' is declared in '{k.unit}' but the FMU "
                f"variable is in '{v.unit}', and these units do not convert."
            )
        return conv

    def _trace(self) -> list[ResolvedConnection]:
        out = []
        for end, sources in self.edges.items():
            if end[0] not in self.components:
                continue  # ends at a system connector: reached by tracing from FMU inputs
            if end[0] in self.replace and end[1] not in self.components[end[0]].model.by_name:
                log.info("%s.%s: the replacement FMU has no such input; the signal is dropped", *end)
                continue
            if len(sources) > 1:
                names = ", ".join(f"{s[0]}.{s[1]}" for s, _ in sources)
                raise SspError(
                    f"'{self.file}': input '{end[0]}.{end[1]}' has {len(sources)} sources "
                    f"({names}); an input takes exactly one."
                )
            out.append(self._chain(end, sources[0]))
        out.sort(key=lambda c: (c.target.component, c.target.variable.name))
        return out

    def _chain(self, end: tuple[str, str], first: tuple[tuple[str, str], object]) -> ResolvedConnection:
        from .ssp import Connection

        target = self._port(end)
        conv = self._var_to_connector(end, into=True)  # applied last
        chain: list[Conversion] = [conv]
        cur_end, (src, conn) = end, first
        seen = {end}
        notes = []
        while True:
            assert isinstance(conn, Connection)
            step = self._connection_conversion(src, cur_end, conn)
            chain.append(step)
            if not step.is_identity:
                notes.append(str(step))
            if src[0] in self.components:
                break
            nxt = self.edges.get(src)
            if not nxt or src in seen:
                raise SspError(
                    f"'{self.file}': input '{end[0]}.{end[1]}' is connected to system "
                    f"connector '{src[0]}.{src[1]}', which has no source in the system."
                )
            seen.add(src)
            cur_end, (src, conn) = src, nxt[0]
        chain.append(self._var_to_connector(src, into=False))
        total = IDENTITY
        for c in reversed(chain):
            total = total.then(c)
        source = self._port(src)
        return ResolvedConnection(source, target, total, "; ".join(notes))

    def _connection_conversion(self, src: tuple[str, str], end: tuple[str, str], conn: object) -> Conversion:
        from .ssp import Connection

        assert isinstance(conn, Connection)
        su, sreg = self._unit_of(src)
        tu, _ = self._unit_of(end)
        conv = IDENTITY
        if not conn.suppress_unit_conversion:
            c = sreg.conversion(su, tu)
            if c is None:
                raise SspError(
                    f"'{self.file}': connection {src[0]}.{src[1]} -> {end[0]}.{end[1]} joins "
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
                self._bind(b, prefix + c.name)
        for b in system.bindings:
            self._bind(b, None, prefix)

    def _bind(self, b: ParameterBinding, component: str | None, prefix: str = "") -> None:
        mapping = {m.source: m for m in b.mapping}
        for p in b.parameters:
            name = p.name
            if b.prefix:
                if not name.startswith(b.prefix):
                    continue
                name = name[len(b.prefix) :]
            value = p.value
            m = mapping.get(p.name)
            if m is not None:
                name = m.target
                if m.transformation is not None and isinstance(value, float):
                    value = m.transformation.factor * value + m.transformation.offset
            dotted = f"{component}.{name}" if component else prefix + name
            try:
                port = self._resolve_param(dotted)
            except InputError as e:
                self.problems.append(f"parameter '{p.name}' in '{b.file}': {e}")
                continue
            if p.unit and port.variable.unit and isinstance(value, float):
                reg = UnitRegistry.of(self.components[port.component].units.units, self.ssd.units, b.units)
                conv = reg.conversion(p.unit, port.variable.unit)
                if conv is None:
                    self.problems.append(
                        f"parameter '{p.name}' in '{b.file}' is given in '{p.unit}', which does "
                        f"not convert to '{port.variable.unit}' of {port.name}"
                    )
                    continue
                value = conv(value)
            self.params.append(ParameterAssignment(port, value, b.file))

    def _resolve_param(self, dotted: str) -> Port:
        parts = dotted.split(".")
        for i in range(len(parts) - 1, 0, -1):
            comp = ".".join(parts[:i])
            if comp in self.components:
                info = self.components[comp]
                var = ".".join(parts[i:])
                if var in info.model.by_name:
                    return Port(comp, info.model.by_name[var])
                raise InputError(f"component '{comp}' has no variable '{var}'")
        raise InputError(f"'{dotted}' names no component variable")
