"""Sampling: the campaign's cases, from its levels (a full factorial) and distributions.

Distributions are sampled on the unit cube by ``grid``, ``random``, ``lhs`` or ``sobol``
(Saltelli's design for Sobol indices, from ``scipy.stats.qmc``) and mapped through each
factor's inverse distribution function; every point is crossed with every level, fault file
and seed. A case's identity is a hash of what it runs, so a resumed campaign knows it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .study import Campaign

__all__ = ["cases", "unit_points", "trunk_of", "trunk_values", "trunk_fault"]


def unit_points(c: Campaign) -> tuple[np.ndarray, list[str]]:
    """Unit-cube points for the sampled factors, and each point's design label (Sobol: A, B, AB<i>)."""
    from scipy.stats import qmc

    d = len(c.sampled)
    if d == 0:
        return np.zeros((1, 0)), [""]
    n = c.samples
    if c.method == "grid":
        axis = (np.arange(n) + 0.5) / n
        pts = np.array(list(itertools.product(axis, repeat=d)))
        return pts, [""] * len(pts)
    if c.method == "random":
        pts = np.random.default_rng(c.sampling_seed).random((n, d))
        return pts, [""] * n
    if c.method == "lhs":
        pts = qmc.LatinHypercube(d=d, seed=c.sampling_seed).random(n)
        return pts, [""] * n
    # Saltelli's design: A, B and AB_i (A with column i from B), N (d + 2) points
    base = qmc.Sobol(d=2 * d, scramble=True, seed=c.sampling_seed).random(n)
    a, b = base[:, :d], base[:, d:]
    blocks, labels = [a, b], ["A"] * n + ["B"] * n
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        blocks.append(ab)
        labels += [f"AB{i}"] * n
    return np.vstack(blocks), labels


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.generic):
        return x.item()
    return x


def cases(c: Campaign) -> Iterator[dict[str, Any]]:
    """Every case of the campaign, in a stable order: ``{case, values, seed, fault, design, row}``."""
    pts, labels = unit_points(c)
    sampled = c.sampled
    columns = [f.ppf(pts[:, j]) for j, f in enumerate(sampled)]
    rows = {lab: 0 for lab in set(labels)}
    point_rows = []
    for lab in labels:
        point_rows.append(rows[lab])
        rows[lab] += 1
    leveled = c.leveled
    combos = list(itertools.product(*(f.levels for f in leveled))) if leveled else [()]
    faults: list[Path | None] = list(c.faults) or [None]
    for k in range(len(pts)):
        point = {f.name: float(col[k]) for f, col in zip(sampled, columns, strict=True)}
        for combo in combos:
            values = {f.name: _jsonable(x) for f, x in zip(leveled, combo, strict=True)}
            values.update(point)
            for fault in faults:
                for seed in c.seeds:
                    ident: list[Any] = [sorted(values.items()), seed, fault.name if fault else None]
                    if c.branches:  # the same case branched is another case
                        ident.append(c.branch_at if c.branch_at is not None else str(c.branch_from))
                    case = {
                        "case": hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:16],
                        "values": values,
                        "seed": seed,
                        "fault": str(fault) if fault else None,
                        "design": labels[k],
                        "row": point_rows[k],
                    }
                    if c.sandbox:
                        case["sandbox"] = list(c.sandbox)
                    if c.branches:
                        case["trunk"] = trunk_of(c, seed, values, str(fault) if fault else None)
                    yield case


def trunk_values(c: Campaign, values: dict[str, Any]) -> dict[str, Any]:
    """Return the values of a case that act before the branch (its trunk's)."""
    before = {f.name for f in c.before_branch}
    return {k: v for k, v in values.items() if k in before}


def trunk_fault(c: Campaign, fault: str | None) -> str | None:
    """Return a case's fault file if it acts before the branch (it is then its trunk's)."""
    return fault if fault is not None and fault in c.trunk_faults else None


def trunk_of(c: Campaign, seed: int, values: dict[str, Any], fault: str | None = None) -> str:
    """Name the trunk of a case: its seed and what acts before the branch (``from``: the file)."""
    if c.branch_from is not None:
        return "from-" + hashlib.sha256(str(c.branch_from).encode()).hexdigest()[:12]
    tf = trunk_fault(c, fault)
    ident = [c.branch_at, seed, sorted(trunk_values(c, values).items()), Path(tf).name if tf else None]
    return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:12]
