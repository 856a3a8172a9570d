"""The checks of OSP-IS connections, against the FMUs and their model descriptions.

libcosim connects two groups when they have as many nested groups and variables (paired by
position), and each pair when one is an output and the other an input of the same type;
it does not look at the groups' kinds, units or axes. OSP's validator does (its rules
VE_VariableConnection, VE_VariableGroupConnection, VE_<Quantity>, VE_<Port>); so does
cosim. What libcosim could not connect stops the run (``problems``); what it would
connect against the contract (a Force to a Torque, newtons to metres, an x axis to a y,
a port whose effort and flow point the same way, a unit that its BaseUnit contradicts)
is a contract problem: ``cosim validate`` fails on it, a run warns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..fmi import FmuModel
from ..units import BASE_UNITS, BUILTIN_UNITS
from .model_description import FIXED, PORTS, QUANTITIES, SINGLE, OspGroup, OspModelDescription, OspVariable

__all__ = ["GroupChecker"]

_OUT = ("output", "calculatedParameter")
_GENERIC = {"Generic", "VariableGroup"}


class GroupChecker:
    """Expands and checks the connections of one system structure."""

    def __init__(
        self,
        path: Path,
        models: dict[str, FmuModel],
        descriptions: dict[str, OspModelDescription | None],
        problems: list[str],
        contract: list[str],
    ) -> None:
        self.path = path
        self.models = models
        self.descriptions = descriptions
        self.problems = problems
        self.contract = contract
        self._connected: dict[tuple[str, str], int] = {}
        for sim, md in descriptions.items():
            if md is not None:
                self._description(sim, md)

    # -- variables -------------------------------------------------------------------------

    def variables(
        self, sa: str, va: str, sb: str, vb: str, line: int | None
    ) -> tuple[str, str, str, str] | None:
        """Return the connection (source, variable, target, variable), or None (a problem said why)."""
        where = f"{self.path}:{line}"
        ends = []
        for sim, var in ((sa, va), (sb, vb)):
            model = self.models.get(sim)
            if model is None:
                if not any(f"simulator '{sim}'" in p for p in self.problems):
                    self.problems.append(f"{where}: no simulator (or function) '{sim}' is declared")
                return None
            v = model.find(var) if hasattr(model, "find") else model.by_name.get(var)
            if v is None:
                self.problems.append(f"{where}: '{sim}' has no variable '{var}' (its FMU {model.model_name})")
                return None
            ends.append((sim, var, v))
        (sa, va, a), (sb, vb, b) = ends
        if a.causality in _OUT:
            src, dst = ends[0], ends[1]
        elif b.causality in _OUT:
            src, dst = ends[1], ends[0]
        else:
            self.problems.append(
                f"{where}: {sa}.{va} ({a.causality}) and {sb}.{vb} ({b.causality}): neither is an output"
            )
            return None
        if dst[2].causality != "input" and not (
            dst[2].causality == "parameter" and dst[2].variability == "tunable"
        ):
            self.problems.append(
                f"{where}: {src[0]}.{src[1]} feeds {dst[0]}.{dst[1]}, whose causality is {dst[2].causality} "
                "(an input is needed)"
            )
            return None
        if _type(src[2]) != _type(dst[2]):
            self.problems.append(
                f"{where}: {src[0]}.{src[1]} is {src[2].type}, {dst[0]}.{dst[1]} is {dst[2].type}: "
                "a connection joins variables of one type"
            )
            return None
        key = (dst[0], dst[1])
        if key in self._connected:
            self.problems.append(f"{where}: {dst[0]}.{dst[1]} is already fed (line {self._connected[key]})")
            return None
        self._connected[key] = line or 0
        return src[0], src[1], dst[0], dst[1]

    # -- groups ----------------------------------------------------------------------------

    def group(self, sim: str, name: str, line: int | None) -> OspGroup | None:
        """Return simulator ``sim``'s group ``name`` (or None: a problem says why)."""
        where = f"{self.path}:{line}"
        if sim not in self.models:
            self.problems.append(f"{where}: no simulator '{sim}' is declared")
            return None
        md = self.descriptions.get(sim)
        if md is None:
            self.problems.append(
                f"{where}: simulator '{sim}' has no OSP-IS model description "
                f"({self.models[sim].model_name}_OspModelDescription.xml beside its FMU or this file), "
                f"so its group '{name}' is undefined"
            )
            return None
        g = md.find(name)
        if g is None:
            known = ", ".join(sorted(x.name for x in md.all_groups())) or "none"
            self.problems.append(
                f"{where}: '{sim}' has no variable group '{name}' in {md.path} (it has: {known})"
            )
        return g

    def groups(self, a: Any, b: Any, line: int | None) -> list[tuple[str, str, str, str]]:
        """Expand a group connection into variable connections, checking it on the way."""
        ga, gb = self.group(a.simulator, a.name, line), self.group(b.simulator, b.name, line)
        if ga is None or gb is None:
            return []
        return self._pair(a.simulator, ga, b.simulator, gb, line)

    def _pair(
        self, sa: str, ga: OspGroup, sb: str, gb: OspGroup, line: int | None
    ) -> list[tuple[str, str, str, str]]:
        where = f"{self.path}:{line}: {sa}:{ga.name} -> {sb}:{gb.name}"
        if ga.kind != gb.kind and not ({ga.kind, gb.kind} & _GENERIC):
            self.contract.append(f"{where}: a {ga.kind} is connected to a {gb.kind} (different group types)")
        if len(ga.groups) != len(gb.groups) or len(ga.variables) != len(gb.variables):
            self.problems.append(
                f"{where}: the groups differ in size: {len(ga.groups)} groups and {len(ga.variables)} "
                f"variables against {len(gb.groups)} and {len(gb.variables)}"
            )
            return []
        out = []
        for x, y in zip(ga.groups, gb.groups, strict=True):
            out += self._pair(sa, x, sb, y, line)
        for va, vb in zip(ga.variables, gb.variables, strict=True):
            pair = self.variables(sa, va.ref, sb, vb.ref, line)
            if pair is None:
                continue
            out.append(pair)
            self._units(where, sa, va, sb, vb)
            if va.axis and vb.axis and va.axis != vb.axis:
                self.contract.append(
                    f"{where}: {va.ref} (axis {va.axis}) is connected to {vb.ref} (axis {vb.axis})"
                )
        return out

    def _units(self, where: str, sa: str, va: OspVariable, sb: str, vb: OspVariable) -> None:
        ua, ub = self._unit(sa, va), self._unit(sb, vb)
        if ua is None or ub is None:
            return
        if ua[1] != ub[1]:
            self.contract.append(
                f"{where}: {va.ref} is in {ua[0]} ({_dim(ua[1])}), {vb.ref} in {ub[0]} ({_dim(ub[1])}): "
                "incompatible units"
            )
        elif ua[2] != ub[2]:
            self.contract.append(
                f"{where}: {va.ref} is in {ua[0]}, {vb.ref} in {ub[0]}: the same dimension but another "
                "scale, which neither libcosim nor an OSP-IS connection converts"
            )

    def _unit(self, sim: str, v: OspVariable) -> tuple[str, tuple[float, ...], tuple[float, float]] | None:
        """(name, exponents, (factor, offset)) of a group variable: its OSP unit, else its FMU's."""
        name = v.unit
        if name is None:
            var = self.models[sim].by_name.get(v.ref)
            name = getattr(var, "unit", None)
        if not name:
            return None
        md = self.descriptions.get(sim)
        if md is not None and name in md.units:
            d = md.units[name]
            return name, tuple(d[:8]), (d[8], d[9])
        u = self.models[sim].units.get(name) or BUILTIN_UNITS.get(name)
        if u is None:
            return None
        return name, tuple(float(e) for e in u.exponents), (u.factor, u.offset)

    # -- one model description ----------------------------------------------------------------

    def _description(self, sim: str, md: OspModelDescription) -> None:
        model = self.models.get(sim)
        for p in md.problems:
            self.contract.append(p)
        for name, d in md.units.items():
            known = BUILTIN_UNITS.get(name)
            if known is not None and tuple(float(e) for e in known.exponents) != tuple(d[:8]):
                self.contract.append(
                    f"{md.path}: unit '{name}' is defined as {_dim(tuple(d[:8]))}, "
                    f"but '{name}' is {known.dimension()}"
                )
        for g in md.all_groups():
            where = f"{md.path}:{g.line}: group '{g.name}' ({g.kind})"
            n = len(g.variables)
            if g.kind in QUANTITIES and not 1 <= n <= 3:
                self.contract.append(f"{where} has {n} variables; a quantity has 1 to 3")
            if g.kind in SINGLE and n != 1:
                self.contract.append(f"{where} has {n} variables; it has exactly 1")
            if g.kind in FIXED and n != FIXED[g.kind]:
                self.contract.append(f"{where} has {n} variables; it has {FIXED[g.kind]}")
            axes = [v.axis for v in g.variables if v.axis]
            if len(axes) != len(set(axes)):
                self.contract.append(f"{where} names an axis twice")
            if model is None:
                continue
            causalities = set()
            for v in g.variables:
                var = model.by_name.get(v.ref)
                if var is None:
                    self.contract.append(
                        f"{where}: its variable '{v.ref}' is not in the FMU {model.model_name}"
                    )
                    continue
                causalities.add(var.causality)
            if g.kind in QUANTITIES and len(causalities) > 1:
                self.contract.append(f"{where} mixes causalities ({', '.join(sorted(causalities))})")
            if g.kind in PORTS:
                self._port(where, g, model)

    def _port(self, where: str, g: OspGroup, model: FmuModel) -> None:
        """Check that a port's effort and flow point opposite ways (VE_<Port>_1)."""
        effort, flow = PORTS[g.kind]
        parts = {x.kind: x for x in g.groups}
        if effort not in parts or flow not in parts:
            self.contract.append(f"{where} needs a {effort} and a {flow} group")
            return

        def causality(x: OspGroup) -> set[str]:
            return {model.by_name[v.ref].causality for v in x.variables if v.ref in model.by_name}

        ce, cf = causality(parts[effort]), causality(parts[flow])
        if ce and cf and ce == cf:
            self.contract.append(
                f"{where}: its {effort} and its {flow} are both {'/'.join(sorted(ce))}; a port's effort and "
                "flow go opposite ways"
            )


def _type(v: Any) -> str:
    t = getattr(v, "signal_type", None) or v.type
    return "Real" if t in ("Real", "Float64", "Float32") else str(t)


def _dim(exps: tuple[float, ...]) -> str:
    parts = [b if e == 1 else f"{b}{e:g}" for b, e in zip(BASE_UNITS, exps, strict=False) if e]
    return ".".join(parts) or "1"
