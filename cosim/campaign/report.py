"""The report: ``report.md`` and its figures, made from ``results.parquet`` alone.

The success rate with its 95 % Wilson interval, per level of each factor (with a figure),
the failures by phase and reason, Sobol indices with bootstrap intervals for Saltelli's
design, and a success map when two factors vary.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from .results import METRICS, read_results
from .statistics import sobol_from_design, wilson
from .study import Campaign, load_campaign

__all__ = ["report", "main_report"]


def report(out: str | Path, c: Campaign | None = None) -> Path:
    """Write ``report.md`` and its figures from ``results.parquet``; return the report's path."""
    import matplotlib

    matplotlib.use("Agg")
    out = Path(out)
    rows = read_results(out).to_pylist()
    n = len(rows)
    k = sum(bool(r["success"]) for r in rows)
    lo, hi = wilson(k, n)
    engine = {"case", "trunk", "seed", "fault", "design", "row", "success", "failure", "phase_reached",
              "sim_time_s", "wall_time_s", *METRICS}  # fmt: skip
    factor_names = [f.name for f in c.factors] if c else sorted({key for r in rows for key in r} - engine)
    lines = [
        f"# Campaign: {c.path.name if c else out.name}",
        "",
        f"{n} cases: **{k} succeeded, {100 * k / n if n else 0:.1f} %** "
        f"(95 % Wilson interval {100 * lo:.1f}-{100 * hi:.1f} %).",
        "",
    ]
    if c is not None and c.branches:
        lines += _branch_section(out, c, rows)
    for name in factor_names:
        lines += _factor_section(out, rows, name)
    lines += _failures_section(rows)
    if c is not None and c.method == "sobol" and c.sampled:
        lines += _sobol_section(rows, c)
    if len(factor_names) == 2 and n:
        lines += _map_section(out, rows, *factor_names)
    walls = [r["wall_time_s"] for r in rows if r.get("wall_time_s") is not None]
    if walls:
        lines += [f"Wall time per case: median {np.median(walls):.2f} s, "
                  f"total {sum(walls):.0f} s of worker time.", ""]  # fmt: skip
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def _branch_section(out: Path, c: Campaign, rows: list[dict]) -> list[str]:
    """Return how the cases branched: from which checkpoint, how many trunks, and why that many."""
    from .branching import read_trunks

    if c.branch_from is not None:
        return [f"Every case went on from the checkpoint `{c.branch_from.name}`; a seed other than its "
                "own gave the noise a new stream from there.", ""]  # fmt: skip
    trunks = read_trunks(out)
    used = {r.get("trunk") for r in rows}
    mine = [t for name, t in trunks.items() if name in used]
    walls = sum(float(t.get("wall_time_s") or 0.0) for t in mine)
    before = [f.name for f in c.before_branch]
    why = "one per seed"
    if before:
        why += f" and setting of {', '.join(before)}, which act(s) before the branch"
    failed = [t for t in mine if not t.get("checkpoint")]
    lines = [
        f"Every case went on from its trunk's checkpoint at t = {c.branch_at:g} s: {len(mine)} trunk(s), "
        f"{why}, run once each ({walls:.0f} s of worker time in all); what the cases vary "
        f"({', '.join(f.name for f in c.factors if f.at_branch) or 'their faults'}) acts from the branch on.",
        "",
    ]
    if failed:
        lines += [f"{len(failed)} trunk(s) ended before the branch; their cases are failures.", ""]
    return lines


def _levels(rows: list[dict], name: str) -> list[tuple[str, list[dict]]]:
    """Group the rows by a factor's value: each level (up to 8), else the value's quartiles."""
    vals = [r.get(name) for r in rows]
    numeric = [v for v in vals if isinstance(v, int | float)]
    if len(set(vals)) <= 8:
        levels = sorted(set(vals), key=lambda x: (str(type(x)), x))
        return [(repr(lv), [r for r in rows if r.get(name) == lv]) for lv in levels]
    groups = []
    if numeric:
        edges = np.quantile(numeric, [0, 0.25, 0.5, 0.75, 1.0])
        for a, b in itertools.pairwise(edges):
            sel = [r for r in rows if r.get(name) is not None and a <= r[name] <= b]
            groups.append((f"{a:.3g}-{b:.3g}", sel))
    return groups


def _factor_section(out: Path, rows: list[dict], name: str) -> list[str]:
    """Return the success rate per level of one factor: a table and a bar chart with the intervals."""
    import matplotlib.pyplot as plt

    groups = _levels(rows, name)
    lines = [f"## {name}", "", "| level | cases | success | 95 % interval |", "|---|---|---|---|"]
    rates, errs, labels = [], [], []
    for lab, g in groups:
        kk = sum(bool(r["success"]) for r in g)
        a, b = wilson(kk, len(g))
        rate = kk / len(g) if g else 0.0
        lines.append(f"| {lab} | {len(g)} | {100 * rate:.1f} % | {100 * a:.1f}-{100 * b:.1f} % |")
        rates.append(rate)
        errs.append((rate - a, b - rate))
        labels.append(lab)
    lines.append("")
    if groups:
        fig, ax = plt.subplots(figsize=(6, 3.2))
        ax.bar(range(len(rates)), rates, yerr=np.array(errs).T, capsize=4, color="tab:blue")
        ax.set_xticks(range(len(rates)), labels, rotation=20, fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_ylabel("success rate")
        ax.set_title(name)
        fig.tight_layout()
        png = out / f"success_{name.replace('/', '_')}.png"
        fig.savefig(png, dpi=110)
        plt.close(fig)
        lines += [f"![{name}]({png.name})", ""]
    return lines


def _failures_section(rows: list[dict]) -> list[str]:
    """Return the failures by the phase reached and the reason."""
    failed = [r for r in rows if not r["success"]]
    if not failed:
        return []
    table: dict[tuple[str, str], int] = {}
    for r in failed:
        key = (str(r.get("phase_reached")), str(r.get("failure")))
        table[key] = table.get(key, 0) + 1
    lines = ["## Failures", "", "| phase reached | failure | cases |", "|---|---|---|"]
    lines += [f"| {p} | {f} | {m} |" for (p, f), m in sorted(table.items(), key=lambda x: -x[1])]
    return [*lines, ""]


def _sobol_section(rows: list[dict], c: Campaign) -> list[str]:
    """Return the first-order and total Sobol indices of success and every metric."""
    d, nb = len(c.sampled), c.samples
    lines = ["## Sobol indices", "", f"First-order (S1) and total (ST) indices over the sampled "
             f"factors, from Saltelli's design with N = {nb} (outputs averaged over seeds, levels "
             "and faults), with 95 % bootstrap intervals: with a small N they are wide, and an "
             "index whose interval holds 0 is not told apart from none.", ""]  # fmt: skip
    outputs = ["success", *[m for m in METRICS if any(r.get(m) is not None for r in rows)]]
    for o in outputs:
        acc: dict[tuple[str, int], list[float]] = {}
        for r in rows:
            v = r.get(o)
            if v is None:
                continue
            acc.setdefault((r["design"], r["row"]), []).append(float(v))
        keys = [("A", i) for i in range(nb)] + [("B", i) for i in range(nb)]
        keys += [(f"AB{j}", i) for j in range(d) for i in range(nb)]
        missing = sum(k not in acc for k in keys)
        if missing:
            why = "their cases failed before it was measured" if o != "success" else "unfinished"
            lines += [f"- {o}: no indices, {missing} of {len(keys)} design points have no value ({why})", ""]
            continue
        fa = np.array([np.mean(acc[("A", i)]) for i in range(nb)])
        fb = np.array([np.mean(acc[("B", i)]) for i in range(nb)])
        fab = np.array([[np.mean(acc[(f"AB{j}", i)]) for i in range(nb)] for j in range(d)])
        if np.var(np.concatenate([fa, fb])) == 0:
            lines += [f"- {o}: constant over the design (no variance to apportion)", ""]
            continue
        import warnings

        with warnings.catch_warnings():  # a factor with no effect at all: BCa has no interval
            warnings.simplefilter("ignore")
            s1, st, s1l, s1h, stl, sth = sobol_from_design(fa, fb, fab, bootstrap=999)
        lines += [f"**{o}**", "", "| factor | S1 | 95 % | ST | 95 % |", "|---|---|---|---|---|"]

        def ci(a: float, b: float) -> str:
            return f"{a:.2f} to {b:.2f}" if np.isfinite(a) and np.isfinite(b) else "none (no effect)"

        for j, f in enumerate(c.sampled):
            lines.append(f"| {f.name} | {s1[j]:.2f} | {ci(s1l[j], s1h[j])} | {st[j]:.2f} | "
                         f"{ci(stl[j], sth[j])} |")  # fmt: skip
        lines.append("")
    return lines


def _map_section(out: Path, rows: list[dict], fx: str, fy: str) -> list[str]:
    """Return the success map of two numeric factors: every case on their plane, green where it succeeded."""
    import matplotlib.pyplot as plt

    raw = [(r.get(fx), r.get(fy)) for r in rows]
    if not all(isinstance(v, int | float) for pair in raw for v in pair):
        return []
    xs = [float(x) for x, _ in raw]  # type: ignore[arg-type]
    ys = [float(y) for _, y in raw]  # type: ignore[arg-type]
    fig, ax = plt.subplots(figsize=(5, 4))
    col = ["tab:green" if r["success"] else "tab:red" for r in rows]
    ax.scatter(xs, ys, c=col, s=18)
    ax.set_xlabel(fx)
    ax.set_ylabel(fy)
    ax.set_title("success (green) and failure (red)")
    fig.tight_layout()
    png = out / "success_map.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return ["## Success map", "", f"![success map]({png.name})", ""]


def main_report(out: str | Path, campaign_file: str | Path | None = None) -> Path:
    """Rebuild the report of a finished (or partial) campaign folder."""
    c = load_campaign(campaign_file) if campaign_file else None
    return report(out, c)
