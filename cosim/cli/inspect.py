"""``cosim inspect``: what a system or FMU declares, and how cosim will run it."""

from __future__ import annotations

import argparse
from typing import Any

from ..algorithm import feedthrough_components
from ..graph import feedthrough_loops, step_order
from ..system import SystemStructure, load_system

__all__ = ["register"]


def register(sub: Any) -> None:
    """Add the ``inspect`` subcommand."""
    p = sub.add_parser("inspect", help="list components, ports with units, connections and steps")
    p.add_argument("system", help="SYSTEM.ssp, folder, .ssd or MODEL.fmu")
    p.set_defaults(func=run)


def _fmt(x: object) -> str:
    return "" if x is None else str(x)


def run(args: argparse.Namespace) -> int:
    """Print the report."""
    s = load_system(args.system)
    print(f"System '{s.name}' ({s.path})")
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
        print(
            f"\nComponent '{name}': {c.source} (FMI {md.fmi_version}, {md.generation_tool or 'unknown tool'})"
        )
        print(f"  step {_fmt(step) or 'base'} s; guid {md.guid}; sha256 {md.sha256[:16]}")
        print(f"  {'variable':32} {'causality':12} {'type':9} {'unit':8} {'start':>10} {'min':>8} {'max':>8}")
        for v in md.variables:
            print(
                f"  {v.name:32} {v.causality:12} {v.type:9} {_fmt(v.unit):8} {_fmt(v.start):>10} "
                f"{_fmt(v.min):>8} {_fmt(v.max):>8}"
            )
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
            print(f"  {a.port.name} = {a.value!r}   ({a.origin})")


def _schedule(s: SystemStructure) -> None:
    names = list(s.components)
    edges: dict[str, set[str]] = {n: set() for n in names}
    for c in s.connections:
        if c.source.component != c.target.component:
            edges[c.source.component].add(c.target.component)
    order, delayed = step_order(names, edges, feedthrough_components(s))
    print("\nGauss-Seidel order: " + " -> ".join(order))
    if delayed:
        print("Loops broken by a one-step delay on: " + ", ".join(f"{a} -> {b}" for a, b in delayed))
    pe: dict[str, set[str]] = {}
    for c in s.connections:
        pe.setdefault(c.source.name, set()).add(c.target.name)
    for name, info in s.components.items():
        inputs = [v.name for v in info.model.variables if v.causality == "input"]
        for out, deps in info.model.output_dependencies.items():
            for d in inputs if deps is None else deps:
                pe.setdefault(f"{name}.{d}", set()).add(f"{name}.{out}")
    loops = feedthrough_loops(pe)
    if loops:
        print("Algebraic loops (direct feed-through): " + "; ".join(" -> ".join(x) for x in loops))
    if s.problems:
        print("\nProblems:")
        for problem in s.problems:
            print(f"  {problem}")
