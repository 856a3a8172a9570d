"""libcosim's functions (LinearTransformation, Sum, VectorSum) as FMUs, for OSP system structures.

One C binary (``cosim/native/functions.c``, built with cosim or compiled once into the cache)
implements all three; each function of a system becomes an FMU in the cache: that binary, a
modelDescription with the function's signals as libcosim names them, and
``resources/function.txt`` with its definition. So a function steps, records, checkpoints
and is validated like any component.

Signals: a LinearTransformation has ``in`` and ``out`` (``out = factor * in + offset``); a
Sum ``in[0]`` .. ``in[n-1]`` and ``out``; a VectorSum of dimension d ``in[i][j]`` and
``out[j]`` (its signal groups ``in[i]`` and ``out``).
"""

from __future__ import annotations

import hashlib
import io
import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from ..errors import InputError

__all__ = ["FUNCTION_TYPE", "function_fmu", "signals"]

#: the component type of a function in the SSD model
FUNCTION_TYPE = "application/x-cosim-osp-function"
_KINDS = {"LinearTransformation": 0, "Sum": 1, "VectorSum": 2}
_OUT0 = 100000
_SOURCE = Path(__file__).resolve().parents[1] / "native" / "functions.c"


def _cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "cosim"


def signals(kind: str, n: int, d: int) -> tuple[list[str], list[str]]:
    """Return the function's input and output signals, by value reference order."""
    if kind == "LinearTransformation":
        return ["in"], ["out"]
    if kind == "Sum":
        return [f"in[{i}]" for i in range(n)], ["out"]
    return [f"in[{i}][{j}]" for i in range(n) for j in range(d)], [f"out[{j}]" for j in range(d)]


def _library() -> Path:
    """Return the functions' binary: installed with cosim, else compiled once into the cache."""
    here = _SOURCE.parent
    digest = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()[:16]
    for lib in sorted(here.glob("_functions*.so")):
        if lib.stat().st_mtime >= _SOURCE.stat().st_mtime:  # built from these sources
            return lib
    lib = _cache() / f"functions-{digest}.so"
    if lib.is_file():
        return lib
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise InputError(
            "This system uses libcosim functions (Sum, VectorSum ...), whose FMU needs a C compiler once: "
            "install gcc, or install cosim (pip install .), which builds it."
        )
    lib.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        out = Path(tmp) / lib.name
        flags = ["-shared", "-fPIC", "-O2", "-ffp-contract=off", "-std=c99", "-fvisibility=hidden"]
        cmd = [cc, *flags, str(_SOURCE), "-o", str(out)]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise InputError(f"Compiling the functions' FMU failed: {proc.stderr.strip()}")
        os.replace(out, lib)
    return lib


def _model_description(kind: str, n: int, d: int, guid: str) -> str:
    ins, outs = signals(kind, n, d)
    rows = []
    for k, name in enumerate(ins):
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{k}" causality="input" '
                    'variability="continuous"><Real start="0"/></ScalarVariable>')  # fmt: skip
    for j, name in enumerate(outs):
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{_OUT0 + j}" causality="output" '
                    'variability="continuous"><Real/></ScalarVariable>')  # fmt: skip
    deps = []
    for j in range(len(outs)):
        idx = [i * d + j + 1 for i in range(n)] if kind == "VectorSum" else [k + 1 for k in range(len(ins))]
        deps.append(f'      <Unknown index="{len(ins) + j + 1}" dependencies="{" ".join(map(str, idx))}"/>')
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<fmiModelDescription fmiVersion="2.0" modelName="cosim.osp.{kind}" guid="{guid}" '
        f'description="libcosim\'s {kind} function (cosim)" generationTool="cosim" '
        'variableNamingConvention="flat" numberOfEventIndicators="0">\n'
        '  <CoSimulation modelIdentifier="cosim_function" canHandleVariableCommunicationStepSize="true" '
        'canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>\n'
        "  <ModelVariables>\n" + "\n".join(rows) + "\n  </ModelVariables>\n"
        "  <ModelStructure>\n    <Outputs>\n" + "\n".join(deps) + "\n    </Outputs>\n"
        "    <InitialUnknowns>\n" + "\n".join(deps) + "\n    </InitialUnknowns>\n  </ModelStructure>\n"
        "</fmiModelDescription>\n"
    )


def function_fmu(kind: str, n: int, d: int, factor: float = 1.0, offset: float = 0.0) -> Path:
    """Return the FMU of one function (made once into the cache)."""
    lib = _library()
    spec = f"{_KINDS[kind]} {n} {d} {factor!r} {offset!r}\n"
    h = hashlib.sha256(spec.encode() + lib.read_bytes())
    guid = "{" + h.hexdigest()[:32] + "}"
    target = _cache() / "functions" / f"{kind}-{h.hexdigest()[:16]}.fmu"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for arc, data in (
            ("modelDescription.xml", _model_description(kind, n, d, guid).encode()),
            ("resources/function.txt", spec.encode()),
            ("binaries/linux64/cosim_function.so", lib.read_bytes()),
        ):
            info = zipfile.ZipInfo(arc, (1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    with tempfile.NamedTemporaryFile(dir=target.parent, delete=False) as f:
        f.write(buf.getvalue())
    os.replace(f.name, target)
    return target
