"""The study file: its format, and every check made before anything runs.

See :mod:`cosim.campaign` for the format. :func:`load_campaign` reads a TOML file and
checks every key, every variable against the system and every value against its range,
raising one :class:`~cosim.errors.InputError` that names the file and the key.

A study that branches (``[branch] at = T``, or ``from = "FILE"``, a checkpoint) runs what
comes before T once per trunk and every case from its trunk's checkpoint: a factor whose
variable is a tunable parameter or an input is set at the branch; a fixed parameter acts
from the start, so its values make trunks of their own (``at``; a ``from`` study cannot
vary it).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CosimError, InputError

__all__ = ["Factor", "Campaign", "load_campaign", "DISTRIBUTIONS", "METHODS"]

DISTRIBUTIONS = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("mean", "std"),
    "loguniform": ("low", "high"),
}
METHODS = ("grid", "random", "lhs", "sobol")


@dataclass(frozen=True)
class Factor:
    """One varied parameter: ``levels`` (a list) or a ``distribution`` with its arguments.

    ``at_branch``: in a study that branches, whether its value is set at the branch (a
    tunable parameter or an input) rather than from the start (a fixed parameter).
    """

    name: str
    levels: tuple[Any, ...] = ()
    distribution: str | None = None
    args: tuple[float, ...] = ()
    at_branch: bool = True

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Map unit-interval samples to the distribution's values."""
        from scipy import stats

        a, b = self.args
        if self.distribution == "uniform":
            return a + (b - a) * u
        if self.distribution == "loguniform":
            return np.exp(np.log(a) + (np.log(b) - np.log(a)) * u)
        if self.distribution == "normal":
            return stats.norm.ppf(u, loc=a, scale=b)
        return stats.lognorm.ppf(u, s=b, scale=math.exp(a))


@dataclass
class Campaign:
    """A parsed, validated campaign file."""

    path: Path
    system: Path
    seeds: list[int]
    factors: list[Factor]
    method: str = "grid"
    samples: int = 8
    sampling_seed: int = 0
    #: fault files (None: a case without faults, ``"none"`` in the file)
    faults: list[Path | None] = field(default_factory=list)
    stop_time: float | None = None
    step: float | None = None
    keep: str = "failed"
    #: the time the cases branch from their trunks (``[branch] at``), or the checkpoint they
    #: all start from (``[branch] from``); neither: every case from the start
    branch_at: float | None = None
    branch_from: Path | None = None
    #: the fault files with an event timed before the branch: they act in the trunk (a trunk
    #: for each); the others are applied at the branch (conditions are looked at from there)
    trunk_faults: frozenset[str] = frozenset()
    #: the components every case runs sandboxed (``sandbox = ["thrusters"]``, or ``"all"``)
    sandbox: tuple[str, ...] = ()

    @property
    def sampled(self) -> list[Factor]:
        """The factors with a distribution."""
        return [f for f in self.factors if f.distribution]

    @property
    def leveled(self) -> list[Factor]:
        """The factors with levels."""
        return [f for f in self.factors if not f.distribution]

    @property
    def branches(self) -> bool:
        """Whether the cases start from checkpoints."""
        return self.branch_at is not None or self.branch_from is not None

    @property
    def before_branch(self) -> list[Factor]:
        """The factors that act before the branch (each of their settings makes a trunk)."""
        return [f for f in self.factors if not f.at_branch] if self.branches else []


def _err(path: Path, key: str, what: str) -> InputError:
    return InputError(f"The campaign file '{path}', key '{key}': {what}. Nothing was run.")


KEYS = {"system", "seeds", "parameters", "sampling", "faults", "stop_time", "step", "keep", "branch",
        "sandbox"}  # fmt: skip


def load_campaign(path: str | Path) -> Campaign:
    """Read and check a campaign file: every key, every variable against the system, every range.

    Raises :class:`InputError` naming the file and the key before anything runs.
    """
    from ..system import load_system

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as e:
        raise InputError(f"The campaign file '{path}' cannot be read ({e.strerror}).") from e
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"The campaign file '{path}' is not valid TOML: {e}.") from e
    for k in data:
        if k not in KEYS:
            raise _err(path, k, f"unknown key; the keys are {', '.join(sorted(KEYS))}")
    if "system" not in data:
        raise _err(path, "system", "missing: name the .ssp (or folder, .fmu) to run")

    def resolve(p: str) -> Path:
        for base in (path.parent, Path.cwd()):
            if (base / p).exists():
                return (base / p).resolve()
        return (path.parent / p).resolve()

    system = resolve(str(data["system"]))
    if not system.exists():
        raise _err(path, "system", f"'{data['system']}' does not exist (looked beside the file, in the cwd)")
    seeds = _seeds(path, data.get("seeds", [1]))
    sampling = data.get("sampling", {})
    method = sampling.get("method", "grid")
    if method not in METHODS:
        raise _err(path, "sampling.method", f"'{method}' is not one of {', '.join(METHODS)}")
    samples = int(sampling.get("samples", 8))
    if samples < 1:
        raise _err(path, "sampling.samples", "must be at least 1")
    keep = data.get("keep", "failed")
    if keep not in ("none", "failed", "all"):
        raise _err(path, "keep", f"'{keep}': use none, failed or all")
    structure = load_system(system)
    at, start = _branch(path, data.get("branch"), resolve, structure)
    factors = [_factor(path, name, spec, structure) for name, spec in data.get("parameters", {}).items()]
    if start is not None:
        fixed = [f.name for f in factors if not f.at_branch]
        if fixed:
            raise _err(path, "branch.from", f"the cases start from a checkpoint, so they cannot vary "
                       f"{', '.join(fixed)}: fixed parameters act from the start (use [branch] at, which "
                       "runs a trunk per setting of them)")  # fmt: skip
    faults = _faults(path, data.get("faults", {}).get("files", []), resolve)
    before = _faults_before(path, faults, at, start)
    c = Campaign(
        path, system, seeds, factors, method, samples, int(sampling.get("seed", 0)), faults,
        data.get("stop_time"), data.get("step"), keep, at, start, before,
    )  # fmt: skip
    c.sandbox = _sandbox(path, data.get("sandbox", []), structure)
    if method == "sobol" and not c.sampled:
        raise _err(path, "sampling.method", "sobol needs at least one parameter with a distribution")
    return c


def _sandbox(path: Path, raw: Any, structure: Any) -> tuple[str, ...]:
    """Return the components to sandbox: a list of names, or ``"all"``; checked against the system."""
    if raw == "all":
        names: list[str] = ["all"]
    elif isinstance(raw, list) and all(isinstance(n, str) for n in raw):
        names = list(raw)
    else:
        raise _err(path, "sandbox", 'give a list of component names, or "all"')
    unknown = [n for n in names if n != "all" and n not in structure.components]
    if unknown:
        raise _err(path, "sandbox", f"{', '.join(unknown)} is not a component of the system; its components "
                   f"are {', '.join(structure.components)}")  # fmt: skip
    if names:
        from ..sandbox import require

        try:
            require()
        except CosimError as e:
            raise _err(path, "sandbox", str(e)) from None
    return tuple(names)


def parse_seeds(spec: str, where: str = "--seeds") -> list[int]:
    """``"20"`` (1..20), ``"101-200"``, ``"11,21-40"``: the seeds a spec names, in order, once each."""
    out: list[int] = []
    try:
        parts = [p.strip() for p in str(spec).split(",") if p.strip()]
        if len(parts) == 1 and "-" not in parts[0]:
            n = int(parts[0])
            if n < 1:
                raise ValueError
            return list(range(1, n + 1))
        for p in parts:
            lo, dash, hi = p.partition("-")
            a, b = int(lo), int(hi) if dash else int(lo)
            if b < a:
                raise ValueError
            out += [s for s in range(a, b + 1) if s not in out]
    except ValueError:
        raise InputError(f"{where} {spec!r}: give a count (20), a range (101-200) or a list "
                         "(11,21-40).") from None  # fmt: skip
    if not out:
        raise InputError(f"{where} {spec!r}: names no seed.")
    return out


def _seeds(path: Path, raw: Any) -> list[int]:
    if isinstance(raw, str):
        try:
            return parse_seeds(raw)
        except InputError:
            raise _err(path, "seeds", f"{raw!r}: give a list of integers, a count, or a range as a string "
                       '("101-200", "11,21-40")') from None  # fmt: skip
    if isinstance(raw, int) and not isinstance(raw, bool):
        if raw < 1:
            raise _err(path, "seeds", "a count must be at least 1")
        return list(range(1, raw + 1))
    if isinstance(raw, list) and raw and all(isinstance(s, int) for s in raw):
        return list(raw)
    raise _err(path, "seeds", "give a list of integers or a count")


def _factor(path: Path, name: str, spec: Any, structure: Any) -> Factor:
    """Check one ``[parameters]`` entry against the system; return its factor."""
    key = f"parameters.{name}"
    if structure.ssd is None:  # one FMU: its variables may be named without the component
        only = next(iter(structure.components))
        if not name.startswith(only + "."):
            name = f"{only}.{name}"
    try:
        port = structure.port(name)
    except CosimError as e:
        raise _err(path, key, f"no such variable in '{structure.shown.name}': {e}") from None
    v = port.variable
    if v.causality not in ("parameter", "input"):
        raise _err(path, key, f"'{name}' has causality {v.causality}: only parameters and inputs vary")
    at_branch = not (v.causality == "parameter" and v.variability in ("fixed", "constant"))
    lo, hi = getattr(v, "min", None), getattr(v, "max", None)

    def check(x: float, what: str) -> None:
        if (lo is not None and x < lo) or (hi is not None and x > hi):
            raise _err(path, key, f"{what} {x!r} is outside the variable's declared range [{lo}, {hi}]")

    if isinstance(spec, list):
        if not spec:
            raise _err(path, key, "an empty list of levels")
        for x in spec:
            if isinstance(x, int | float) and not isinstance(x, bool):
                check(float(x), "the level")
        return Factor(name, levels=tuple(spec), at_branch=at_branch)
    if not isinstance(spec, dict):
        raise _err(path, key, "give a list of levels or a table with a distribution")
    dist = spec.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise _err(path, key, f"unknown distribution {dist!r}; use {', '.join(DISTRIBUTIONS)}")
    try:
        args = tuple(float(spec[a]) for a in DISTRIBUTIONS[dist])
    except KeyError as e:
        raise _err(path, key, f"the {dist} distribution needs {', '.join(DISTRIBUTIONS[dist])}") from e
    if dist in ("uniform", "loguniform"):
        if not args[0] < args[1]:
            raise _err(path, key, "low must be below high")
        check(args[0], "low")
        check(args[1], "high")
    elif args[1] <= 0:
        raise _err(path, key, "std must be positive")
    return Factor(name, distribution=dist, args=args, at_branch=at_branch)


def _faults(path: Path, raw: list[Any], resolve: Any) -> list[Path | None]:
    """Return the fault files; ``"none"`` stands for the cases without faults."""
    out: list[Path | None] = []
    for f in raw:
        if str(f).lower() == "none":
            out.append(None)
            continue
        p = resolve(str(f))
        if not p.exists():
            raise _err(path, "faults.files", f"'{f}' does not exist")
        out.append(p)
    return out


def _faults_before(
    path: Path, faults: list[Path | None], at: float | None, start: Path | None
) -> frozenset[str]:
    """Return the fault files with an event timed before the branch (refused with ``from``)."""
    if at is None and start is None:
        return frozenset()
    from ..checkpoint import read_checkpoint
    from ..faults import load_faults

    t = at if at is not None else read_checkpoint(start).time  # type: ignore[arg-type]
    early = set()
    for f in faults:
        if f is None:
            continue
        sc = load_faults(f)
        if any(e.time is not None and e.time < t for e in sc.events):
            if start is not None:
                why = f"'{f.name}' has an event before the checkpoint's time ({t:g} s), where the cases start"
                raise _err(path, "faults.files", f"{why} (use [branch] at: the trunks run it)")
            early.add(str(f))
    return frozenset(early)


def _branch(path: Path, raw: Any, resolve: Any, structure: Any) -> tuple[float | None, Path | None]:
    """Read ``[branch]``: ``at`` (a time) or ``from`` (a checkpoint of this system)."""
    if raw is None:
        return None, None
    if not isinstance(raw, dict) or set(raw) - {"at", "from"} or len(raw) != 1:
        raise _err(path, "branch", 'give exactly one of at = TIME (s) and from = "FILE.checkpoint"')
    if "at" in raw:
        at = raw["at"]
        if not isinstance(at, int | float) or isinstance(at, bool) or not math.isfinite(at) or at <= 0:
            raise _err(path, "branch.at", f"{at!r} is not a positive time in seconds")
        return float(at), None
    from ..checkpoint import incompatibilities, read_checkpoint

    cp_path = resolve(str(raw["from"]))
    try:
        cp = read_checkpoint(cp_path)
    except CosimError as e:
        raise _err(path, "branch.from", str(e)) from None
    bad = incompatibilities(cp, structure)
    if bad:
        raise _err(path, "branch.from", f"'{cp_path}' is not a checkpoint of this system: {'; '.join(bad)}")
    return None, cp_path
