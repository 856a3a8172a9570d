"""Step order from the connection graph, and algebraic loops from output dependencies."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

__all__ = ["strongly_connected", "step_order", "feedthrough_loops"]


def strongly_connected(nodes: Sequence[str], edges: dict[str, set[str]]) -> list[list[str]]:
    """Return the strongly connected components in topological order (Tarjan, iterative).

    Ties are broken by the order of ``nodes``, so the result is deterministic.
    """
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    rank = {n: i for i, n in enumerate(nodes)}
    for root in nodes:
        if root in index:
            continue
        work: list[tuple[str, Iterable[str]]] = [
            (root, iter(sorted(edges.get(root, ()), key=rank.__getitem__)))
        ]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, it = work[-1]
            advanced = False
            for nxt in it:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(edges.get(nxt, ()), key=rank.__getitem__))))
                    advanced = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                out.append(sorted(comp, key=rank.__getitem__))
    out.reverse()
    return out


def step_order(
    nodes: Sequence[str], edges: dict[str, set[str]], feedthrough: set[str] | None = None
) -> tuple[list[str], list[tuple[str, str]]]:
    """Return a Gauss–Seidel order and the (source, target) edges that it must delay.

    Sources come before their targets wherever the graph allows. Inside a loop,
    components without direct feed-through (their outputs depend on their state only,
    as their FMUs declare) step first, so the one-step delay falls on their inputs,
    where it costs the least accuracy; then the declaration order decides. The edges
    pointing backwards are delayed by one step.
    """
    ft = feedthrough or set()
    rank = {n: i for i, n in enumerate(nodes)}
    order: list[str] = []
    for scc in strongly_connected(nodes, edges):
        order.extend(sorted(scc, key=lambda n: (n in ft, rank[n])))
    pos = {n: i for i, n in enumerate(order)}
    delayed = sorted((a, b) for a, targets in edges.items() for b in targets if a != b and pos[a] >= pos[b])
    return order, delayed


def feedthrough_loops(port_edges: dict[str, set[str]]) -> list[list[str]]:
    """Return the algebraic loops (cycles through direct feed-through) among ports."""
    nodes = sorted(set(port_edges) | {t for ts in port_edges.values() for t in ts})
    loops = []
    for scc in strongly_connected(nodes, port_edges):
        if len(scc) > 1 or scc[0] in port_edges.get(scc[0], set()):
            loops.append(scc)
    return loops
