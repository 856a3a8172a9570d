"""Static interface checks (``cosim validate``).

Every problem at once, each with where, what was expected, what was found, and what to do.

The JSON form (``--format json``) is stable::

    {"file": "...", "ok": false, "schema_version": 1,
     "problems": [{"severity": "error", "code": "unit-mismatch", "component": "...",
                   "connector": "...", "expected": "...", "found": "...",
                   "message": "...", "hint": "..."}],
     "notes": [{"code": "unit-conversion", ...}]}
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import CosimError
from .fmi import FmuModel, load_model
from .osp import is_osp, read_osp
from .replace import Replacement, replacement_model
from .ssp import Connector, SystemStructureDescription, read_ssd
from .ssp.annotations import Contract, connector_contract
from .ssp.model import Connection, System
from .units import BUILTIN_UNITS, Unit, UnitRegistry

if TYPE_CHECKING:
    from .system import SystemStructure

__all__ = ["Problem", "Report", "validate"]

_SOURCE_KINDS = {"output", "parameter", "calculatedParameter", "constant", "inout", "local", "unspecified"}
_TARGET_KINDS = {"input", "parameter", "inout", "structuralParameter", "unspecified"}


@dataclass(frozen=True)
class Problem:
    """One finding of validation."""

    code: str
    message: str
    component: str = ""
    connector: str = ""
    expected: str = ""
    found: str = ""
    hint: str = ""
    severity: str = "error"


@dataclass
class Report:
    """All findings for one file.

    ``warnings`` are a foreign file's departures from the standard that cosim works
    around (schema problems, undeclared prefixes, unknown parameter names, empty mapping
    entries): listed, but not failures unless ``strict``, which makes them errors.
    """

    file: str
    problems: list[Problem] = field(default_factory=list)
    notes: list[Problem] = field(default_factory=list)
    warnings: list[Problem] = field(default_factory=list)
    strict: bool = False

    @property
    def ok(self) -> bool:
        """True when no error was found (and, when strict, no warning)."""
        return not self.problems and not (self.strict and self.warnings)

    def add(self, code: str, message: str, **kw: str) -> None:
        """Record an error."""
        self.problems.append(Problem(code, message, **kw))

    def warn(self, code: str, message: str, **kw: str) -> None:
        """Record a recoverable departure from the standard (an error with ``strict``)."""
        self.warnings.append(Problem(code, message, severity="error" if self.strict else "warning", **kw))

    def note(self, code: str, message: str, **kw: str) -> None:
        """Record an accepted, noteworthy fact (e.g. a unit conversion)."""
        self.notes.append(Problem(code, message, severity="info", **kw))

    def to_json(self) -> dict[str, object]:
        """Return the stable JSON form."""
        return {
            "file": self.file,
            "ok": self.ok,
            "schema_version": 1,
            "strict": self.strict,
            "problems": [asdict(p) for p in self.problems],
            "warnings": [asdict(p) for p in self.warnings],
            "notes": [asdict(p) for p in self.notes],
        }

    def to_text(self) -> str:
        """Readable form: one paragraph per problem."""
        lines = []
        for p in self.problems:
            where = ".".join(x for x in (p.component, p.connector) if x)
            s = f"error [{p.code}] {where + ': ' if where else ''}{p.message}"
            if p.expected or p.found:
                s += f" (expected {p.expected or '-'}, found {p.found or '-'})"
            if p.hint:
                s += f" Hint: {p.hint}"
            lines.append(s)
        for w in self.warnings:
            where = ".".join(x for x in (w.component, w.connector) if x)
            s = f"{w.severity} [{w.code}] {where + ': ' if where else ''}{w.message}"
            if w.hint:
                s += f" Hint: {w.hint}"
            lines.append(s)
        for n in self.notes:
            where = ".".join(x for x in (n.component, n.connector) if x)
            lines.append(f"note [{n.code}] {where + ': ' if where else ''}{n.message}")
        errors = len(self.problems) + (len(self.warnings) if self.strict else 0)
        verdict = "OK" if self.ok else f"{errors} problem(s)"
        if self.warnings and not self.strict:
            verdict += f", {len(self.warnings)} warning(s) (--strict makes them errors)"
        lines.append(f"{self.file}: {verdict}")
        return "\n".join(lines)


def validate(
    path: str | Path, replace: Mapping[str, Replacement] | None = None, strict: bool = False
) -> Report:
    """Check an SSP system (or a single FMU) without running it.

    With ``replace``, the named components' slots hold other FMUs (``--replace``): their
    SSD connectors, connections and parameter bindings are the contract those must meet.
    With ``strict``, the warnings (schema problems, recoverable defects) are errors.
    """
    p = Path(path)
    report = Report(str(p), strict=strict)
    replace = dict(replace or {})
    if p.suffix.lower() == ".fmu":
        _check_fmu(p, "", report)
        return report
    if is_osp(p):
        ssd = read_osp(p)
        checked = "the schema of libcosim's OspSystemStructure (0.1, 0.2.0)"
        for prob in ssd.problems:
            report.add("osp", prob, hint="Neither libcosim nor cosim can connect it: fix the file or group.")
        for prob in ssd.contract_problems:
            report.add("osp-contract", prob, hint="It would run, against the OSP-IS interface contract.")
    else:
        ssd = read_ssd(p)
        checked = "the official SSP 1.0 schema" if ssd.version == "1.0" else "cosim's SSP 2.0 structure check"
    for s in ssd.schema_problems:
        report.warn(
            "schema",
            f"{ssd.path.name} (version {ssd.version}) departs from {checked}: {s}",
            hint="cosim reads the file anyway; fix it in the tool that wrote it.",
        )
    for w in ssd.warnings:
        report.warn("recovered", w)
    _unit_definitions(ssd.units, "the SSD", "", report)
    checker = _Checker(ssd, report, replace)
    checker.run()
    unknown = sorted(set(replace) - set(checker.models))
    for u in unknown:
        report.add(
            "unknown-component",
            f"--replace names '{u}', which the system does not have",
            component=u,
            hint=f"Use one of: {', '.join(checker.models)}.",
        )
    if report.ok:
        from .system import load_system

        try:
            structure = load_system(p, replace)
        except CosimError as e:
            report.add("resolution", str(e))
        else:
            for prob in structure.problems:
                report.add("resolution", prob, hint="Fix the SSD or the SSV parameter set.")
            for comp in replace:
                if comp in structure.components:
                    _try_instantiate(structure, comp, report)
            known = set(ssd.warnings)
            for w in structure.warnings:
                if w not in known:
                    report.warn("resolution", w)
            _parameter_ranges(structure, report)
    return report


def _try_instantiate(structure: SystemStructure, comp: str, report: Report) -> None:
    """Instantiate a replacement in a sandboxed worker: a broken or hostile binary fails there, not here."""
    from .fmi.remote import RemoteSlave
    from .sandbox import SandboxPolicy, host

    info = structure.components[comp]
    why_not = host().usable
    policy = SandboxPolicy(comp) if why_not is None else None
    where = "in a sandboxed worker process" if policy is not None else "in a worker process (unconfined)"
    if why_not is not None:
        report.warn("sandbox", f"component '{comp}': the replacement is tried unconfined: {why_not}")
    slave = None
    try:
        slave = RemoteSlave(info.model, comp, interface=info.interface, timeout=60.0, sandbox=policy)
        slave.instantiate()
        slave.setup(0.0)  # its initialization runs the supplier's code too
    except CosimError as e:
        report.add(
            "instantiation",
            f"the replacement FMU could not be instantiated (tried {where}): {e}",
            component=comp,
            hint="The FMU's binary is faulty or needs a library this machine lacks; ask its supplier.",
        )
    else:
        report.note("instantiated", f"the replacement FMU loads and instantiates ({where})", component=comp)
    finally:
        if slave is not None:
            slave.close()
    if slave is not None and slave.denials is not None:
        for act, d in slave.denials.acts.items():
            example = f" ({d['examples'][0]})" if d["examples"] else ""
            report.warn("sandbox", f"component '{comp}': while instantiated, the replacement tried and was "
                                   f"denied: {act} x{d['count']}{example}")  # fmt: skip


def _parameter_ranges(structure: SystemStructure, report: Report) -> None:
    """Parameters bound by the SSV files must lie within the FMU variables' ranges."""
    for a in structure.parameters:
        v = a.port.variable
        if isinstance(a.value, bool) or not isinstance(a.value, int | float):
            continue
        lo = v.min if v.min is not None else -math.inf
        hi = v.max if v.max is not None else math.inf
        if not lo <= float(a.value) <= hi:
            report.add(
                "parameter-range",
                f"the value bound in '{a.origin}' is outside the variable's declared range",
                component=a.port.component,
                connector=v.name,
                expected=f"[{v.min}, {v.max}]",
                found=repr(a.value),
                hint="Change the SSV value, or check the unit it is given in.",
            )


def _check_fmu(path: Path, comp: str, report: Report, rep: Replacement | None = None) -> FmuModel | None:
    try:
        model = replacement_model(rep, path) if rep is not None else load_model(path)
    except CosimError as e:
        report.add("fmu-unreadable", str(e), component=comp, hint="Check the FMU file.")
        return None
    for prob in model.validation_problems:
        report.warn(
            "model-description",
            f"modelDescription.xml: {prob}",
            component=comp,
            hint="The FMU's exporter wrote an invalid modelDescription; cosim runs it anyway. Report it "
            "to its supplier.",
        )
    try:
        model.binary_path()
    except CosimError as e:
        report.add("no-binary", str(e), component=comp)
    _unit_definitions(model.units.values(), f"the modelDescription of '{path.name}'", comp, report)
    return model


def _unit_definitions(units: Iterable[Unit], where: str, comp: str, report: Report) -> None:
    """Check that a unit with a standard name is defined as that unit (m is not kg, km is 1000 m)."""
    for u in units:
        std = BUILTIN_UNITS.get(u.name)
        if std is None:
            continue
        if u.exponents[:7] == std.exponents[:7] and u.exponents[7] != std.exponents[7]:
            continue  # with or without rad (rpm as 1/min or as 2 pi rad/min): both conventions exist
        if u.exponents != std.exponents:
            report.add(
                "unit-definition",
                f"{where} defines unit '{u.name}' with the base-unit exponents of {u.dimension() or '1'}, "
                f"but '{u.name}' is {std.dimension() or 'dimensionless'}",
                component=comp,
                expected=std.dimension() or "1",
                found=u.dimension() or "1",
                hint="Fix the BaseUnit exponents of the unit definition (a supplier's exporter bug).",
            )
        elif not (
            math.isclose(u.factor, std.factor, rel_tol=1e-9)
            and math.isclose(u.offset, std.offset, abs_tol=1e-9)
        ):
            report.add(
                "unit-definition",
                f"{where} defines unit '{u.name}' as {u.factor:g}*SI + {u.offset:g}, but '{u.name}' is "
                f"{std.factor:g}*SI + {std.offset:g}",
                component=comp,
                expected=f"factor {std.factor:g}, offset {std.offset:g}",
                found=f"factor {u.factor:g}, offset {u.offset:g}",
                hint="Fix the factor/offset of the unit definition.",
            )


class _Checker:
    def __init__(
        self, ssd: SystemStructureDescription, report: Report, replace: dict[str, Replacement] | None = None
    ) -> None:
        self.ssd = ssd
        self.r = report
        self.replace = replace or {}
        self.contracts: dict[tuple[str, str], Contract] = {}
        self.models: dict[str, FmuModel | None] = {}
        self.connectors: dict[tuple[str, str], Connector] = {}
        self.sources: dict[tuple[str, str], list[tuple[str, str]]] = {}

    def run(self) -> None:
        self._system(self.ssd.system, "")
        self._inputs()

    def _system(self, system: System, prefix: str) -> None:
        for c in system.components:
            name = prefix + c.name
            rep = self.replace.get(name)
            base = c.base or self.ssd.root
            exists = rep is not None or (base / c.source).exists()
            model = _check_fmu(base / c.source, name, self.r, rep) if exists else None
            if not exists:
                self.r.add(
                    "missing-fmu",
                    f"the FMU '{c.source}' does not exist in the SSP",
                    component=name,
                    expected=c.source,
                    found="nothing",
                    hint="Add the FMU to the archive under that path, or fix 'source'.",
                )
            self.models[name] = model
            step = c.step_size if c.step_size is not None else (model.default_step if model else None)
            for k in c.connectors:
                self.connectors[(name, k.name)] = k
                self._contract(name, k, step)
                if model is not None:
                    self._connector(name, k, model)
        for sub in system.systems:
            self._system(sub, f"{prefix}{sub.name}.")
        for k in system.connectors:
            self.connectors[(prefix[:-1], k.name)] = k
        for conn in system.connections:
            self._connection(conn, prefix, system)

    def _contract(self, comp: str, k: Connector, step: float | None) -> None:
        """Read a connector's cosim:Contract; its rate must be the component's step."""
        try:
            contract = connector_contract(k.annotations, f"{comp}.{k.name}")
        except CosimError as e:
            self.r.add("contract", str(e), component=comp, connector=k.name)
            return
        if contract is None:
            return
        self.contracts[(comp, k.name)] = contract
        if contract.rate is not None and step is not None and abs(step * contract.rate - 1.0) > 1e-9:
            self.r.add(
                "rate-mismatch",
                f"the contract asks for {contract.rate:g} Hz, but the component steps every {step:g} s",
                component=comp,
                connector=k.name,
                expected=f"{contract.rate:g} Hz (step {1 / contract.rate:g} s)",
                found=f"{1 / step:g} Hz (step {step:g} s)",
                hint="Set the component's stepSize annotation to 1/rate, or fix the contract.",
            )

    def _connector(self, comp: str, k: Connector, model: FmuModel) -> None:
        v = model.by_name.get(k.name)
        if v is None and comp in self.replace and k.kind == "input":
            self.r.note(
                "unused-input",
                f"the replacement '{model.path.name}' has no input for the slot's '{k.name}'; the "
                "signal the system sends there is dropped",
                component=comp,
                connector=k.name,
            )
            return
        if v is None:
            self.r.add(
                "missing-connector",
                f"the FMU '{model.path.name}' has no variable '{k.name}'",
                component=comp,
                connector=k.name,
                expected=f"{k.kind} {k.type}",
                found="no such variable",
                hint="Rename the connector to an FMU variable, or (for a replacement FMU) map the "
                "slot's name to the FMU's variable with --map component=MAPPING.ssm.",
            )
            return
        kind_ok = (
            k.kind == v.causality
            or (k.kind == "inout")
            or (k.kind == "parameter" and v.causality in ("parameter", "input"))
        )
        if not kind_ok:
            self.r.add(
                "causality-mismatch",
                f"connector kind '{k.kind}' but FMU causality '{v.causality}'",
                component=comp,
                connector=k.name,
                expected=k.kind,
                found=v.causality,
            )
        if k.type != v.signal_type:
            self.r.add(
                "type-mismatch",
                f"connector type {k.type} but FMU type {v.type}",
                component=comp,
                connector=k.name,
                expected=k.type,
                found=v.type,
            )
        if k.unit and v.unit and k.unit != v.unit:
            reg = UnitRegistry.of(model.units, self.ssd.units)
            into = v.causality in ("input", "parameter")  # values go connector -> FMU
            src, dst = (k.unit, v.unit) if into else (v.unit, k.unit)
            conv = reg.conversion(src, dst)
            if conv is None:
                self.r.add(
                    "unit-mismatch",
                    f"unit '{v.unit}' of the FMU does not convert to the connector's '{k.unit}'",
                    component=comp,
                    connector=k.name,
                    expected=k.unit,
                    found=v.unit,
                    hint="Map the connector to a variable of the same dimension, or fix the units.",
                )
            else:
                a, b = ("connector", "FMU") if into else ("FMU", "connector")
                self.r.note(
                    "unit-conversion",
                    f"{a} unit '{src}' -> {b} unit '{dst}': {conv}",
                    component=comp,
                    connector=k.name,
                )

    def _endpoint_exists(self, elem: str, conn: str) -> bool:
        if (elem, conn) in self.connectors:
            return True
        model = self.models.get(elem)
        return model is not None and conn in model.by_name

    def _kind(self, node: tuple[str, str]) -> str:
        k = self.connectors.get(node)
        m = self.models.get(node[0])
        v = m.by_name.get(node[1]) if m else None
        if node[0] in self.models:
            return v.causality if v is not None else (k.kind if k else "")
        return k.kind if k else ""

    def _gives(self, node: tuple[str, str], here: str) -> bool:
        kind = self._kind(node)
        if node[0] in self.models:
            return kind in ("output", "calculatedParameter", "local")
        inside = node[0] == here
        return kind in (("input", "parameter") if inside else ("output", "calculatedParameter"))

    def _takes(self, node: tuple[str, str], here: str) -> bool:
        kind = self._kind(node)
        if node[0] in self.models:
            return kind in ("input", "parameter", "structuralParameter")
        inside = node[0] == here
        return kind in (("output", "calculatedParameter") if inside else ("input", "parameter"))

    def _connection(self, c: Connection, prefix: str, system: System) -> None:
        refs = {r.name for r in system.dictionary_refs}
        if c.start_element in refs or c.end_element in refs:
            return  # a signal dictionary: checked when the system is resolved
        start = (prefix[:-1] if c.start_element is None else prefix + c.start_element, c.start_connector)
        end = (prefix[:-1] if c.end_element is None else prefix + c.end_element, c.end_connector)
        if self._gives(end, prefix[:-1]) and self._takes(start, prefix[:-1]):
            start, end = end, start  # SSP: start and end carry no direction; the kinds give it
        ok = True
        for e, role in ((start, "start"), (end, "end")):
            if (
                e[0] not in self.models
                and e not in self.connectors
                and not any(s.name == e[0].split(".")[-1] for s in system.systems)
            ):
                self.r.add(
                    "dangling-connection",
                    f"the connection's {role} element '{e[0]}' does not exist",
                    component=e[0],
                    connector=e[1],
                    hint="Fix startElement/endElement.",
                )
                ok = False
            elif not self._endpoint_exists(*e):
                self.r.add(
                    "dangling-connection",
                    f"the connection's {role} connector does not exist",
                    component=e[0],
                    connector=e[1],
                    hint="Declare the connector, or fix the connection's connector name.",
                )
                ok = False
        if not ok:
            return
        self.sources.setdefault(end, []).append(start)
        cs, ce = self.contracts.get(start), self.contracts.get(end)
        if cs and ce and cs.frame and ce.frame and cs.frame != ce.frame:
            self.r.add(
                "frame-mismatch",
                f"{start[0]}.{start[1]} is expressed in the {cs.frame} frame, this input expects {ce.frame}",
                component=end[0],
                connector=end[1],
                expected=ce.frame,
                found=cs.frame,
                hint="Rotate the signal into the input's frame (a component between them), or connect "
                "the matching output.",
            )
        ks, ke = self.connectors.get(start), self.connectors.get(end)
        ms, me = self.models.get(start[0]), self.models.get(end[0])
        vs = ms.by_name.get(start[1]) if ms else None
        ve = me.by_name.get(end[1]) if me else None
        kind_s = ks.kind if ks else (vs.causality if vs else "")
        kind_e = ke.kind if ke else (ve.causality if ve else "")
        inner_s, inner_e = start[0] in self.models, end[0] in self.models
        if inner_s and kind_s not in _SOURCE_KINDS:
            self.r.add(
                "bad-direction",
                f"connection starts at a '{kind_s}', which cannot be a source",
                component=start[0],
                connector=start[1],
                expected="output",
                found=kind_s,
            )
        if inner_e and kind_e not in _TARGET_KINDS:
            self.r.add(
                "bad-direction",
                f"connection ends at a '{kind_e}', which cannot be a target",
                component=end[0],
                connector=end[1],
                expected="input",
                found=kind_e,
            )
        ts = ks.type if ks else (vs.signal_type if vs else "Real")
        te = ke.type if ke else (ve.signal_type if ve else "Real")
        if ts != te:
            self.r.add(
                "type-mismatch",
                f"connection joins {ts} to {te}",
                component=end[0],
                connector=end[1],
                expected=te,
                found=ts,
            )
        us = (ks.unit if ks and ks.unit else None) or (vs.unit if vs else None)
        ue = (ke.unit if ke and ke.unit else None) or (ve.unit if ve else None)
        if not c.suppress_unit_conversion and us and ue and us != ue:
            reg = UnitRegistry.of(ms.units if ms else {}, me.units if me else {}, self.ssd.units)
            conv = reg.conversion(us, ue)
            if conv is None:
                self.r.add(
                    "unit-mismatch",
                    f"connection from {start[0]}.{start[1]} in '{us}' to '{ue}': the units do not convert",
                    component=end[0],
                    connector=end[1],
                    expected=ue,
                    found=us,
                    hint="Connect quantities of one dimension, or use suppressUnitConversion "
                    "with a LinearTransformation.",
                )
            else:
                self.r.note(
                    "unit-conversion",
                    f"from {start[0]}.{start[1]} '{us}' to '{ue}': {conv}",
                    component=end[0],
                    connector=end[1],
                )
        if vs is not None and ve is not None and ts == "Real":
            self._ranges(start, end, vs, ve, us, ue, c.suppress_unit_conversion, ms, me)

    def _ranges(self, start, end, vs, ve, us, ue, suppress, ms, me) -> None:  # type: ignore[no-untyped-def]
        """Check that the source's declared range meets the target's (in the connection's units)."""

        def span(v, model, unit):  # type: ignore[no-untyped-def]
            lo = v.min if v.min is not None else -math.inf
            hi = v.max if v.max is not None else math.inf
            if v.unit and unit and v.unit != unit:
                conv = UnitRegistry.of(model.units if model else {}, self.ssd.units).conversion(v.unit, unit)
                if conv is not None:
                    lo, hi = sorted((conv(lo), conv(hi)))
            return lo, hi

        lo, hi = span(vs, ms, us)
        if us and ue and us != ue and not suppress:
            reg = UnitRegistry.of(ms.units if ms else {}, me.units if me else {}, self.ssd.units)
            conv = reg.conversion(us, ue)
            if conv is not None:
                lo, hi = sorted((conv(lo), conv(hi)))
        tlo, thi = span(ve, me, ue)
        if hi < tlo or lo > thi:
            self.r.add(
                "range-conflict",
                f"{start[0]}.{start[1]} ranges over [{lo:g}, {hi:g}], entirely outside this input's range",
                component=end[0],
                connector=end[1],
                expected=f"[{tlo:g}, {thi:g}]",
                found=f"[{lo:g}, {hi:g}]",
                hint="The two sides cannot agree on any value: check the units and the variables.",
            )
        elif (math.isfinite(lo) and lo < tlo) or (math.isfinite(hi) and hi > thi):
            self.r.note(
                "range-exceeds",
                f"{start[0]}.{start[1]} may range over [{lo:g}, {hi:g}], beyond this input's "
                f"[{tlo:g}, {thi:g}] (the run-time monitor watches it)",
                component=end[0],
                connector=end[1],
            )

    def _inputs(self) -> None:
        for comp, model in self.models.items():
            if model is None:
                continue
            for v in model.variables:
                if v.causality != "input":
                    continue
                names = {v.name} | {n for n, w in model.by_name.items() if w is v}  # mapped slot names
                srcs = [s for n in names for s in self.sources.get((comp, n), [])]
                if len(srcs) > 1:
                    self.r.add(
                        "multiple-sources",
                        f"input has {len(srcs)} sources: " + ", ".join(f"{a}.{b}" for a, b in srcs),
                        component=comp,
                        connector=v.name,
                        expected="one source",
                        found=str(len(srcs)),
                    )
                elif not srcs and v.start is None:
                    self.r.add(
                        "unconnected-input",
                        "input has no source and no start value",
                        component=comp,
                        connector=v.name,
                        hint="Connect it, or bind a value in an SSV parameter set.",
                    )
