"""The study file: its format, and every check made before anything runs.

See :mod:`cosim.campaign` for the format. :func:`load_campaign` reads a TOML file and
checks every key, every variable against the system and every value against its range,
raising one :class:`~cosim.errors.InputError` that names the file and the key.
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
    """One varied parameter: ``levels`` (a list) or a ``distribution`` with its arguments."""

    name: str
    levels: tuple[Any, ...] = ()
    distribution: str | None = None
    args: tuple[float, ...] = ()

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
    faults: list[Path] = field(default_factory=list)
    stop_time: float | None = None
    step: float | None = None
    keep: str = "failed"

    @property
    def sampled(self) -> list[Factor]:
        """The factors with a distribution."""
        return [f for f in self.factors if f.distribution]

    @property
    def leveled(self) -> list[Factor]:
        """The factors with levels."""
        return [f for f in self.factors if not f.distribution]


def _err(path: Path, key: str, what: str) -> InputError:
    return InputError(f"The campaign file '{path}', key '{key}': {what}. Nothing was run.")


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
    known = {"system", "seeds", "parameters", "sampling", "faults", "stop_time", "step", "keep"}
    for k in data:
        if k not in known:
            raise _err(path, k, f"unknown key; the keys are {', '.join(sorted(known))}")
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
    seeds_raw = data.get("seeds", [1])
    if isinstance(seeds_raw, int) and not isinstance(seeds_raw, bool):
        if seeds_raw < 1:
            raise _err(path, "seeds", "a count must be at least 1")
        seeds = list(range(1, seeds_raw + 1))
    elif isinstance(seeds_raw, list) and all(isinstance(s, int) for s in seeds_raw) and seeds_raw:
        seeds = list(seeds_raw)
    else:
        raise _err(path, "seeds", "give a list of integers or a count")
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
    factors = []
    for name, spec in data.get("parameters", {}).items():
        key = f"parameters.{name}"
        if structure.ssd is None:  # one FMU: its variables may be named without the component
            only = next(iter(structure.components))
            if not name.startswith(only + "."):
                name = f"{only}.{name}"
        try:
            port = structure.port(name)
        except CosimError as e:
            raise _err(path, key, f"no such variable in '{system.name}': {e}") from None
        v = port.variable
        if v.causality not in ("parameter", "input"):
            raise _err(path, key, f"'{name}' has causality {v.causality}: only parameters and inputs vary")
        lo = getattr(v, "min", None)
        hi = getattr(v, "max", None)

        def check(x: float, what: str, key: str = key, lo: Any = lo, hi: Any = hi) -> None:
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise _err(path, key, f"{what} {x!r} is outside the variable's declared range [{lo}, {hi}]")

        if isinstance(spec, list):
            if not spec:
                raise _err(path, key, "an empty list of levels")
            for x in spec:
                if isinstance(x, int | float) and not isinstance(x, bool):
                    check(float(x), "the level")
            factors.append(Factor(name, levels=tuple(spec)))
        elif isinstance(spec, dict):
            dist = spec.get("distribution")
            if dist not in DISTRIBUTIONS:
                raise _err(path, key, f"unknown distribution {dist!r}; use {', '.join(DISTRIBUTIONS)}")
            try:
                args = tuple(float(spec[a]) for a in DISTRIBUTIONS[dist])
            except KeyError as e:
                need = ", ".join(DISTRIBUTIONS[dist])
                raise _err(path, key, f"the {dist} distribution needs {need}") from e
            if dist in ("uniform", "loguniform"):
                if not args[0] < args[1]:
                    raise _err(path, key, "low must be below high")
                check(args[0], "low")
                check(args[1], "high")
            elif args[1] <= 0:
                raise _err(path, key, "std must be positive")
            factors.append(Factor(name, distribution=dist, args=args))
        else:
            raise _err(path, key, "give a list of levels or a table with a distribution")
    faults = [resolve(f) for f in data.get("faults", {}).get("files", [])]
    for f, raw in zip(faults, data.get("faults", {}).get("files", []), strict=True):
        if not f.exists():
            raise _err(path, "faults.files", f"'{raw}' does not exist")
    c = Campaign(
        path,
        system,
        seeds,
        factors,
        method,
        samples,
        int(sampling.get("seed", 0)),
        faults,
        data.get("stop_time"),
        data.get("step"),
        keep,
    )
    if method == "sobol" and not c.sampled:
        raise _err(path, "sampling.method", "sobol needs at least one parameter with a distribution")
    return c
