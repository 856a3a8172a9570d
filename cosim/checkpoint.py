"""Checkpoints: a running co-simulation saved at one tick, to go on from in any process.

A checkpoint is the whole execution between two steps: every FMU's serialized state
(FMI ``SerializeFMUstate``), the master's own state (the tick, every held signal, the
fault manipulators, the range monitor, each observer's position) and the system's identity
(each FMU's SHA-256, a hash of the SSD and its parameter files, the run's settings and
cosim's version). It is taken after the step that ends at its time and before the
observers look at that time, so a run that goes on from it records that time first, as
the uninterrupted run did.

The file (``*.checkpoint``) is a zip archive, documented in ``docs/checkpoints.md``:

- ``checkpoint.json``: the manifest (format, version, identity, tick, settings);
- ``fmus/<component>.state``: each FMU's serialized state, as the FMU wrote it;
- ``master/signals.npz``: the signal vectors (numpy, no pickles);
- ``master/state.json``: the manipulators' and monitors' state;
- ``observers/<class>.pickle``: the state of each observer that keeps one (recorder, scene);
- ``faults/<k>-<name>``: the fault files of the run, as they were read.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import pickle
import platform
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import InputError
from .system import SystemStructure

__all__ = ["FORMAT", "VERSION", "Checkpoint", "identity", "read_checkpoint", "incompatibilities"]

FORMAT = "cosim-checkpoint"
#: the layout of the file and of the master's state; another version is refused
VERSION = 1


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def identity(structure: SystemStructure) -> dict[str, Any]:
    """Return what makes a system the same system: its FMUs and its SSP's files."""
    comps = {
        name: {
            "fmu": Path(c.source).name,
            "sha256": c.model.sha256,
            "guid": c.model.guid,
            "fmi_version": c.model.fmi_version,
        }
        for name, c in structure.components.items()
    }
    files: dict[str, str] = {}
    ssd = structure.ssd
    if ssd is not None:
        root = Path(ssd.root)
        for f in sorted(root.rglob("*")):
            if f.is_file() and f.suffix.lower() != ".fmu" and "__pycache__" not in f.parts:
                files[f.relative_to(root).as_posix()] = _sha256(f.read_bytes())
    return {"name": structure.name, "components": comps, "files": files}


def _platform() -> dict[str, str]:
    import fmpy

    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "fmpy": fmpy.__version__,
        "machine": platform.machine(),
        "system": platform.system(),
    }


@dataclass
class Checkpoint:
    """A checkpoint in memory (see the module's docstring for the file)."""

    manifest: dict[str, Any]
    fmu_states: dict[str, bytes]
    signals: dict[str, NDArray[Any]]
    master: dict[str, Any]
    #: by observer class name: its pickled state (observers that keep none: absent)
    observers: dict[str, bytes] = field(default_factory=dict)
    #: the run's fault files: (name, text)
    faults: list[tuple[str, str]] = field(default_factory=list)
    path: Path | None = None

    @property
    def tick(self) -> int:
        """The base step the checkpoint was taken after."""
        return int(self.manifest["tick"])

    @property
    def time(self) -> float:
        """Its simulated time (s)."""
        return float(self.manifest["time"])

    @property
    def run(self) -> dict[str, Any]:
        """The settings of the run it was taken from (start and stop time, step, seed, params...)."""
        run: dict[str, Any] = self.manifest["run"]
        return run

    def write(self, path: str | Path) -> Path:
        """Write the file at ``path`` (atomically: a reader never sees half a checkpoint)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        buf = io.BytesIO()
        np.savez(buf, **self.signals)  # type: ignore[arg-type]
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as z:
            z.writestr("checkpoint.json", json.dumps(self.manifest, indent=1, sort_keys=True))
            for name, data in self.fmu_states.items():
                z.writestr(f"fmus/{name}.state", data)
            z.writestr("master/signals.npz", buf.getvalue())
            z.writestr("master/state.json", json.dumps(self.master))
            for name, data in self.observers.items():
                z.writestr(f"observers/{name}.pickle", data)
            for k, (name, text) in enumerate(self.faults):
                z.writestr(f"faults/{k}-{Path(name).name}", text)
        os.replace(tmp, path)
        self.path = path
        return path


def read_checkpoint(path: str | Path | bytes) -> Checkpoint:
    """Read a checkpoint file (or its bytes); one that is not one (or of another version) is refused."""
    data = path if isinstance(path, bytes) else None
    path = Path("<bytes>") if isinstance(path, bytes) else Path(path)
    try:
        z = zipfile.ZipFile(io.BytesIO(data) if data is not None else path)
    except (OSError, zipfile.BadZipFile) as e:
        raise InputError(
            f"'{path}' is not a readable checkpoint ({e}); give a file that `cosim run --checkpoint-at` "
            "or `--checkpoint-every` wrote."
        ) from e
    with z:
        try:
            manifest = json.loads(z.read("checkpoint.json"))
        except (KeyError, ValueError) as e:
            raise InputError(
                f"'{path}' is not a cosim checkpoint: it has no readable checkpoint.json."
            ) from e
        if manifest.get("format") != FORMAT:
            raise InputError(f"'{path}' is not a cosim checkpoint (format {manifest.get('format')!r}).")
        if manifest.get("version") != VERSION:
            raise InputError(
                f"The checkpoint '{path}' is of version {manifest.get('version')} of the format, written by "
                f"cosim {manifest.get('cosim')}; this cosim reads version {VERSION}. Run it with the cosim "
                "that wrote it, or take the checkpoint again."
            )
        fmus = {n[len("fmus/") : -len(".state")]: z.read(n) for n in z.namelist() if n.startswith("fmus/")}
        with np.load(io.BytesIO(z.read("master/signals.npz")), allow_pickle=False) as npz:
            signals = {k: npz[k].copy() for k in npz.files}
        master = json.loads(z.read("master/state.json"))
        observers = {Path(n).stem: z.read(n) for n in z.namelist() if n.startswith("observers/")}
        faults = []
        for n in sorted((n for n in z.namelist() if n.startswith("faults/")), key=_fault_order):
            faults.append((Path(n).name.split("-", 1)[1], z.read(n).decode()))
    return Checkpoint(manifest, fmus, signals, master, observers, faults, path)


def _fault_order(name: str) -> int:
    return int(Path(name).name.split("-", 1)[0])


def incompatibilities(cp: Checkpoint, structure: SystemStructure) -> list[str]:
    """Return how ``structure`` differs from the system the checkpoint was taken of (empty: it is it)."""
    from . import __version__

    out = []
    if cp.manifest.get("cosim") != __version__:
        out.append(f"it was written by cosim {cp.manifest.get('cosim')}, this is cosim {__version__}")
    was, now = cp.manifest["system"], identity(structure)
    gone = sorted(set(was["components"]) - set(now["components"]))
    new = sorted(set(now["components"]) - set(was["components"]))
    if gone:
        out.append(f"the system has no component {', '.join(gone)} any more")
    if new:
        out.append(f"the system has components it did not have: {', '.join(new)}")
    for name in sorted(set(was["components"]) & set(now["components"])):
        a, b = was["components"][name], now["components"][name]
        if a["sha256"] != b["sha256"]:
            out.append(
                f"component '{name}' is another FMU ({b['fmu']}, SHA-256 {b['sha256'][:12]}..., where the "
                f"checkpoint's was {a['fmu']}, {a['sha256'][:12]}...)"
            )
    changed = sorted(
        k for k in set(was["files"]) | set(now["files"]) if was["files"].get(k) != now["files"].get(k)
    )
    if changed:
        out.append(f"the system's files differ: {', '.join(changed[:6])}{' ...' if len(changed) > 6 else ''}")
    return out


def observer_state(obj: Any) -> bytes:
    """Pickle an observer's state for the file."""
    return pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)


class _ObserverUnpickler(pickle.Unpickler):
    """Observers' states hold plain values, numpy arrays and cosim's or the scenarios' own types."""

    _ALLOWED = ("numpy", "cosim.", "scenarios.", "components.", "collections", "pathlib", "copyreg")

    def find_class(self, module: str, name: str) -> Any:
        if module == "builtins" and name in {"set", "frozenset", "list", "dict", "tuple", "complex", "slice",
                                             "range", "bytearray", "bytes", "str", "int", "float", "bool",
                                             "object"}:  # fmt: skip
            return super().find_class(module, name)
        if module.startswith(self._ALLOWED):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"a checkpoint's observer state may not hold {module}.{name}")


def load_observer_state(data: bytes) -> Any:
    """Unpickle an observer's state, allowing only the types such a state is made of."""
    return _ObserverUnpickler(io.BytesIO(data)).load()


def manifest(
    structure: SystemStructure, tick: int, time: float, run: dict[str, Any], recording: dict[str, Any]
) -> dict[str, Any]:
    """Return a checkpoint's manifest."""
    from . import __version__

    return {
        "format": FORMAT,
        "version": VERSION,
        "cosim": __version__,
        "system": identity(structure),
        "source": str(structure.shown),
        "tick": tick,
        "time": time,
        "run": run,
        "recording": recording,
        "platform": _platform(),
    }
