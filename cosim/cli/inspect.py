"""``cosim inspect``: what a system or FMU declares, and how cosim will run it."""

from __future__ import annotations

import argparse
from typing import Any

from ..algorithm import component_edges, feedthrough_components
from ..graph import step_order
from ..loops import find_loops
from ..system import SystemStructure, load_system

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``inspect`` subcommand."""
    p = sub.add_parser("inspect", help="list components, ports with units, connections and steps")
    p.add_argument("system", nargs="?", help="SYSTEM.ssp, folder, .ssd or MODEL.fmu")
    p.add_argument(
        "--host",
        action="store_true",
        help="say what this machine's kernel offers a sandbox (Landlock ABI, seccomp, namespaces) and which "
        "protections `cosim run --sandbox` would hold",
    )
    p.add_argument("--json", action="store_true", help="with --host: print the report as JSON")
    p.set_defaults(func=run)


def _host(args: argparse.Namespace) -> int:
    """Print what the kernel offers a sandbox."""
    from ..sandbox import host

    rep = host().report()
    if args.json:
        import json

        print(json.dumps(rep, indent=2))
        return 0
    print(f"Landlock: {'ABI ' + str(rep['landlock_abi']) if rep['landlock_abi'] else 'none'}"
          + (f" ({rep['landlock_error']})" if rep["landlock_error"] else ""))  # fmt: skip
    actions = " ".join(rep["seccomp_actions"]) or "-"
    print(f"seccomp filters: {'yes' if rep['seccomp'] else 'no'} (actions: {actions})")
    print(f"user namespaces: {'yes' if rep['user_namespaces'] else 'no'}")
    print(f"--sandbox: {rep['sandbox']}")
    for layer in rep["layers"]:
        print(f"  - {layer}")
    return 0


def _fmt(x: object) -> str:
    """Return a value as it reads best: a number's shortest repr (``0.3``, not ``0.29999999999999999``)."""
    if x is None:
        return ""
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, str):
        try:
            f = float(x)
        except ValueError:
            return x
        if x.strip().lstrip("+-").isdigit():
            return str(int(x))
        return repr(f)
    return str(x)


def run(args: argparse.Namespace) -> int:
    """Print the report."""
    if args.host:
        return _host(args)
    if args.system is None:
        from ..errors import UsageError

        raise UsageError("cosim inspect: give a SYSTEM.ssp, folder, .ssd or MODEL.fmu (or --host).")
    s = load_system(args.system)
    kind = (
        f"SSP {s.ssd.version}"
        if s.ssd is not None
        else f"FMI {next(iter(s.components.values())).model.fmi_version}"
    )
    print(f"System '{s.name}' ({args.system}, {kind})")
    if s.ssd is not None:
        de = s.ssd.default_experiment
        m = s.ssd.master
        print(
            f"  experiment: start {_fmt(de.start_time) or 0} s, stop {_fmt(de.stop_time) or '-'} s; "
            f"base step {_fmt(m.base_step) or 'auto'}; algorithm {m.algorithm or 'gauss-seidel'}"
            + (f"; stop when {m.stop_when}" if m.stop_when else "")
        )
    for name, c in s.components.items():
        md = c.model
        step = c.step_size or md.default_step
        iface = "model exchange, integrated by cosim" if c.interface == "ModelExchange" else "co-simulation"
        print(
            f"\nComponent '{name}': {c.source} (FMI {md.fmi_version} {iface}, "
            f"{md.generation_tool or 'unknown tool'})"
        )
        print(f"  step {_fmt(step) or 'base'} s; guid {md.guid}; sha256 {md.sha256[:16]}")
        print(f"  {'variable':32} {'causality':12} {'type':9} {'unit':8} {'start':>10} {'min':>8} {'max':>8}")
        for v in md.variables:
            name_ = v.name + (f"[{'x'.join(map(str, v.shape))}]" if v.shape else "")
            print(
                f"  {name_:32} {v.causality:12} {v.type:9} {_fmt(v.unit):8} {_fmt(v.start):>10} "
                f"{_fmt(v.min):>8} {_fmt(v.max):>8}"
            )
    if s.system_inputs or s.system_outputs:
        print(f"\nSystem connectors of '{s.system_name}':")
        for p in s.system_inputs.values():
            v = p.variable
            print(f"  {v.name:32} {v.causality:12} {v.type:9} {_fmt(v.unit)}")
        for out in s.system_outputs:
            v = out.target.variable
            print(f"  {v.name:32} {'output':12} {v.type:9} <- {out.source.name}")
    _connections(s)
    _schedule(s)
    return 0


def _connections(s: SystemStructure) -> None:
    if s.connections:
        print("\nConnections:")
        for conn in s.connections:
            conv = "" if conn.conversion.is_identity else f"   [{conn.conversion}]"
            print(f"  {conn.source.name} -> {conn.target.name}{conv}")
    if s.parameters:
        print("\nParameters:")
        for a in s.parameters:
            print(f"  {a.port.name} = {_fmt(a.value)}   ({a.origin})")


def _schedule(s: SystemStructure) -> None:
    names = list(s.components)
    edges = component_edges(s)
    order, delayed = step_order(names, edges, feedthrough_components(s))
    print("\nGauss-Seidel order: " + " -> ".join(order))
    loops = find_loops(s, order)
    if delayed:
        print("Loops broken by a one-step delay on: " + ", ".join(f"{a} -> {b}" for a, b in delayed)
              + (" (but for the algebraic loops below)" if loops else ""))  # fmt: skip
    for g in loops:
        print(f"Algebraic loop {g.name} (direct feed-through; solved at every communication point where "
              f"its FMUs can restore their state, else delayed): {'; '.join(g.connections)}")  # fmt: skip
    if s.problems:
        print("\nProblems:")
        for problem in s.problems:
            print(f"  {problem}")
    if s.warnings:
        print("\nWarnings (read anyway):")
        for w in s.warnings:
            print(f"  {w}")
