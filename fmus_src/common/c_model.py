"""Build a C FMU whose model is written by hand in C on the generic FMI layer (cfmu/skeleton.c).

For a model that CasADi expressions do not fit (tables made from a C library at
initialization, draws of noise that depend on the model's state): the model file defines
``model_calculate`` (initialization mode) and ``model_step``, takes the rest of the
``model.h`` functions and the twin's checks from ``cfmu/hand_model.h``, and includes
``skeleton.c``, as ``cfmu/casadi_model.c`` does for the generated ones. The variables are
the Python twin's :class:`~fmus_src.common.runtime.Var` declarations (through
:class:`~fmus_src.common.casadi_fmu.Core`, which gives the value references and the
modelDescription), so the contract is the twin's by construction; this module writes the
header that names their slots (``R_<NAME>``, ``I_<NAME>``, ``B_<NAME>``: ``eta.z`` is
``R_ETA_Z``), their start values (``R_START``, ``I_START``, ``B_START``), the ranges the
Python twin checks (``RANGES``) and the Real inputs checked for NaN each step
(``REAL_INPUT_SLOTS``, ``REAL_INPUT_NAMES``), then compiles and packs the FMU.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any

import fmpy

from .c_fmu import compile_shared, pack
from .casadi_fmu import CFMU, Core, _c, _cstr
from .python_fmu import main_with_twin

__all__ = ["core_of", "header", "build", "main"]

#: the command-line entry of a build.py (``main(make, __file__)``)
main = main_with_twin

_PREFIX = {"Real": "R", "Integer": "I", "Boolean": "B"}
#: the FMI layer's files a hand-written model is compiled with (they go into its GUID)
_LAYER = ("skeleton.c", "model.h", "noise.h", "casadi_model.h", "checks.h", "hand_model.h")


def _ident(name: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in name).upper()


def header(core: Core, extra: list[str] | None = None) -> str:
    """The model's header: its variables' slots, start values, ranges, and ``extra`` lines."""
    slots = core.slots()
    name = core.identifier
    lines = [
        f"/* {name}: the tables of {name}.c (written by fmus_src/common/c_model.py) */",
        '#include "casadi_model.h" /* Range, T_REAL */',
    ]
    seen: set[str] = set()
    for v in core.variables:
        macro = f"{_PREFIX[v.type]}_{_ident(v.name)}"
        if macro in seen:
            raise SystemExit(f"{name}: two variables make the macro {macro}")
        seen.add(macro)
        lines.append(f"#define {macro} {slots[v.name][1]}")
    for t, decl in (
        ("Real", "double R_START"),
        ("Integer", "int32_t I_START"),
        ("Boolean", "unsigned char B_START"),
    ):
        group = [v for v in core.variables if v.type == t]
        if t == "Real":
            vals = [_c(float(v.start) if v.start is not None else 0.0) for v in group]
        else:
            vals = [str(int(v.start or 0)) for v in group]
        lines.append(f"static const {decl}[] = {{{', '.join(vals) or '0'}}};")
    ranges = []
    for v in core.variables:  # the Python FMU checks its Real parameters and inputs
        if v.causality in ("parameter", "input") and v.type == "Real":
            lo = -float("inf") if v.min is None else float(v.min)
            hi = float("inf") if v.max is None else float(v.max)
            ranges.append(
                f"    {{0, {slots[v.name][1]}, {_c(lo)}, {_c(hi)}, {_cstr(v.causality)}, {_cstr(v.name)}}},"
            )
    if not ranges:
        ranges.append('    {0, -1, 0.0, 0.0, "", ""},')
    lines.append("static const Range RANGES[] = {\n" + "\n".join(ranges) + "\n};")
    real_inputs = [v for v in core.inputs if v.type == "Real"]
    input_slots = ", ".join(str(slots[v.name][1]) for v in real_inputs) or "0"
    input_names = ", ".join(_cstr(v.name) for v in real_inputs) or '""'
    lines.append(f"#define N_REAL_INPUTS {len(real_inputs)}")
    lines.append(f"static const short REAL_INPUT_SLOTS[] = {{{input_slots}}};")
    lines.append(f"static const char *const REAL_INPUT_NAMES[] = {{{input_names}}};")
    return "\n".join([*lines, *(extra or [])]) + "\n"


def build(
    core: Core,
    source: Path,
    out_dir: Path,
    extra: list[str] | None = None,
    sources: list[Path] | None = None,
    include: list[Path] | None = None,
    salt: str = "",
) -> Path:
    """Compile ``source`` (with ``sources``, a library's) on the FMI layer; pack ``<identifier>.fmu``.

    The header ``<identifier>_tables.h`` is written beside it; ``salt`` (a library's version)
    goes into the GUID with everything else the FMU is made of.
    """
    name = core.identifier
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        tables = d / f"{name}_tables.h"
        tables.write_text(header(core, extra))
        h = hashlib.sha256()
        for f in [
            source,
            tables,
            *(CFMU / n for n in _LAYER),
        ]:
            h.update(f.read_bytes())
        h.update(core.model_description("").encode())
        h.update(salt.encode())
        x = h.hexdigest()
        guid = "{" + f"{x[:8]}-{x[8:12]}-{x[12:16]}-{x[16:20]}-{x[20:32]}" + "}"
        lib = compile_shared(
            [source, *(sources or [])],
            d / f"{name}{fmpy.sharedLibraryExtension}",
            include=[d, CFMU, *(include or [])],
            defines=core.defines(guid),
            # the FMI functions only: a library's symbols stay inside (no clash with its other
            # users); pow called as Python calls it (gcc makes pow(x, 2.0) x * x, which libm's
            # pow does not always round alike: 1 ulp in 0.09 % of the squares of [0, 1))
            flags=["-ffp-contract=off", "-fvisibility=hidden", "-fno-builtin-pow"],
        )
        return pack(out_dir / f"{name}.fmu", core.model_description(guid).encode(), lib, name)


def core_of(identifier: str, twin: Any, description: str) -> Core:
    """The variables, value references and modelDescription of a C FMU with a Python twin
    (``twin``: its :class:`~fmus_src.common.runtime.ComponentFmu` class); the numbers are C's."""
    return Core(identifier, twin.VARIABLES, n_states=0, step_size=twin.STEP_SIZE, description=description)
