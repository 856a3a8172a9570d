"""The C FMU generator: CasADi functions + state + parameters -> an FMI 2.0 co-simulation FMU.

A model is written once as CasADi expressions of its inputs, parameters and internal
state (:class:`Core`); this module generates their C code with CasADi, writes the
tables that tie the generated functions to the FMU's variables, and compiles it with
the one generic FMI layer (``cfmu/casadi_model.c`` on ``cfmu/skeleton.c``). Everything
happens at build time: the FMU carries its C sources (``sources/``) and a shared
library with no Python, no CasADi runtime and no file access.

The variables are the same :class:`~fmus_src.common.runtime.Var` declarations a Python
FMU uses, so a C FMU built from a model keeps its Python twin's contract (names,
units, ranges, dependencies, start values) by construction. Usage::

    core = Core("thrusters", ThrustersFmu.VARIABLES, n_states=8, step_size=0.1)
    sp = core.u["thrust_sp[1]"]          # a scalar SX per input / parameter
    core.initial(x0, {"thrust[1]": ...})  # the state and outputs at initialization
    core.update(x1, {"thrust[1]": ...})   # one step from core.x over core.h seconds
    core.build(out_dir)

``core.x`` is the state (an SX column), ``core.t`` the time at the start of the step
and ``core.h`` its length. A model signals a failure with ``error=``: an expression
that is 0, or k for the k-th message of ``errors`` (the FMU then logs it and returns
Error).
"""

from __future__ import annotations

import hashlib
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import fmpy

from cosim.units import BUILTIN_UNITS

from .c_fmu import compile_shared, pack
from .python_fmu import describe, main_with_twin
from .runtime import Var

__all__ = ["Core", "CFMU"]

CFMU = Path(__file__).resolve().parent / "cfmu"
_VR_BASE = {"Real": 0, "Integer": 1000, "Boolean": 2000}
_TYPE_CODE = {"Real": 0, "Integer": 1, "Boolean": 2}


def _c(x: float) -> str:
    """A C double literal that reads back bit for bit."""
    if x == float("inf"):
        return "HUGE_VAL"
    if x == float("-inf"):
        return "-HUGE_VAL"
    return float(x).hex()


def _cstr(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


@dataclass
class Core:
    """A model in CasADi expressions, ready to become a C FMU."""

    identifier: str
    variables: tuple[Var, ...]
    n_states: int
    step_size: float | None = None
    description: str = ""
    #: the Real parameter that bounds the internal step (the step runs ceil(h / bound) times)
    substep: str | None = None
    errors: tuple[str, ...] = ()
    #: build with MX symbols (calls to sub-functions stay calls, ``if_else(..., True)`` short-circuits)
    mx: bool = False
    #: the Integer parameter that seeds the noise streams (:meth:`noise`)
    seed: str = "seed"
    _init: tuple[ca.SX, dict[str, ca.SX], ca.SX] | None = field(default=None, repr=False)
    #: noise streams: (seed offset, the kinds drawn at initialization, the kinds drawn a step)
    _noise: list[tuple[int, str, str]] = field(default_factory=list, repr=False)
    _step: tuple[ca.SX, dict[str, ca.SX], ca.SX] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        for v in self.variables:
            if v.type not in _VR_BASE:
                raise ValueError(f"{self.identifier}.{v.name}: a C FMU has no {v.type} variables")
        self.inputs = [v for v in self.variables if v.causality == "input"]
        self.parameters = [v for v in self.variables if v.causality == "parameter"]
        self.outputs = [v for v in self.variables if v.causality == "output"]
        self.sym = ca.MX if self.mx else ca.SX
        self._u = self.sym.sym("u", max(len(self.inputs), 1))
        self._p = self.sym.sym("p", max(len(self.parameters), 1))
        #: one scalar symbol per input and per parameter (Integer and Boolean as 0/1 doubles)
        self.u = {v.name: self._u[k] for k, v in enumerate(self.inputs)}
        self.p = {v.name: self._p[k] for k, v in enumerate(self.parameters)}
        self.x = self.sym.sym("x", max(self.n_states, 1))
        self.t = self.sym.sym("t")
        self.h = self.sym.sym("h")
        self._w0: list[ca.SX] = []
        self._w: list[ca.SX] = []
        if self.substep is not None and self.substep not in self.p:
            raise ValueError(f"{self.identifier}: substep '{self.substep}' is not a parameter")

    # -- noise --------------------------------------------------------------------------

    def noise(self, init: str, step: str, seed_offset: int = 0) -> tuple[ca.SX, ca.SX]:
        """A stream of random variates: ``init`` for :meth:`initial`, ``step`` every step.

        Each is a string of kinds, one letter a variate: ``n`` standard normal, ``u`` uniform
        on [0, 1). The C layer draws them from cosim's shared generator
        (``components.noise.Noise(seed + seed_offset)``, seed: the :attr:`seed` parameter),
        stream by stream in the order they are declared, so a Python twin drawing the same
        from the same generator gets the same numbers. At initialization every stream starts
        afresh from the seed (as a Python twin's model is made again); a seed set while
        stepping starts stream 1 of each.
        """
        if self.seed not in self.p:
            raise ValueError(f"{self.identifier}: noise needs the Integer parameter '{self.seed}'")
        if set(init + step) - {"n", "u"}:
            raise ValueError(f"{self.identifier}: noise kinds are 'n' (normal) and 'u' (uniform)")
        k = len(self._noise)
        self._noise.append((seed_offset, init, step))
        w0, w = self.sym.sym(f"w0_{k}", len(init)), self.sym.sym(f"w_{k}", len(step))
        self._w0.append(w0)
        self._w.append(w)
        return w0, w

    # -- the model ----------------------------------------------------------------------

    def _outputs(self, y: dict[str, ca.SX], what: str) -> ca.SX:
        names = [v.name for v in self.outputs]
        missing = [n for n in names if n not in y]
        extra = [n for n in y if n not in names]
        if missing or extra:
            raise ValueError(f"{self.identifier} {what}: outputs missing {missing}, not outputs {extra}")
        return ca.vertcat(*(self.sym(y[n]) for n in names)) if names else self.sym.zeros(1)

    def _state(self, x: ca.SX) -> ca.SX:
        x = self.sym(x) if self.n_states else self.sym.zeros(1)
        if x.numel() != max(self.n_states, 1):
            raise ValueError(f"{self.identifier}: the state has {x.numel()} elements, not {self.n_states}")
        return ca.reshape(x, x.numel(), 1)

    def initial(self, x0: ca.SX, y: dict[str, ca.SX], error: ca.SX | float = 0.0) -> None:
        """The state and outputs at initialization, from the inputs and parameters."""
        self._init = (self._state(x0), y, self.sym(error))

    def update(self, x1: ca.SX, y: dict[str, ca.SX], error: ca.SX | float = 0.0) -> None:
        """The state and outputs after a step of ``h`` from state ``x`` at time ``t``."""
        self._step = (self._state(x1), y, self.sym(error))

    def functions(self) -> tuple[ca.Function, ca.Function]:
        """The CasADi functions ``init(u, p) -> (x0, y, err)`` and ``step(x, u, p, t, h) -> (x1, y, err)``."""
        if self._init is None or self._step is None:
            raise ValueError(f"{self.identifier}: call initial() and update() before building")
        # dense outputs: the C layer reads every element (a structural zero would be left unwritten)
        x0, y0, e0 = (ca.densify(a) if not isinstance(a, dict) else a for a in self._init)
        x1, y1, e1 = (ca.densify(a) if not isinstance(a, dict) else a for a in self._step)
        # the noise streams' normals, when the model draws any: one more argument of each
        w0 = [ca.vertcat(*self._w0)] if self._noise else []
        w = [ca.vertcat(*self._w)] if self._noise else []
        init = ca.Function(
            f"{self.identifier}_init",
            [self._u, self._p, *w0],
            [x0, ca.densify(self._outputs(y0, "initial")), e0],
            ["u", "p", *(["w0"] if w0 else [])],
            ["x0", "y", "err"],
        )
        step = ca.Function(
            f"{self.identifier}_step",
            [self.x, self._u, self._p, self.t, self.h, *w],
            [x1, ca.densify(self._outputs(y1, "update")), e1],
            ["x", "u", "p", "t", "h", *(["w"] if w else [])],
            ["x1", "y", "err"],
        )
        for f in (init, step):
            for k in range(f.n_out()):
                if not f.sparsity_out(k).is_dense():
                    raise ValueError(f"{f.name()}: output {k} is not dense")
            if f.has_free():
                raise ValueError(f"{f.name()} depends on symbols that are not inputs: {f.get_free()}")
        return init, step

    # -- code -----------------------------------------------------------------------------

    def slots(self) -> dict[str, tuple[str, int]]:
        """Each variable's (type, slot) in the skeleton's value arrays."""
        count = {t: 0 for t in _VR_BASE}
        out = {}
        for v in self.variables:
            out[v.name] = (v.type, count[v.type])
            count[v.type] += 1
        self.counts = count
        return out

    def value_references(self) -> list[int]:
        """The value references, in the order of the variables."""
        s = self.slots()
        return [_VR_BASE[s[v.name][0]] + s[v.name][1] for v in self.variables]

    def tables(self, init: ca.Function, step: ca.Function) -> str:
        """The C defines and tables of the generated FMU."""
        s = self.slots()
        lines = [
            f"/* {self.identifier}: the tables tying the CasADi functions to the FMU's variables"
            " (written by fmus_src/common/casadi_fmu.py) */",
            '#include "casadi_model.h"',
            f"#define CX_SIZE {max(self.n_states, 1)}",
            f"#define CU_N {len(self.inputs)}",
            f"#define CU_SIZE {max(len(self.inputs), 1)}",
            f"#define CP_N {len(self.parameters)}",
            f"#define CP_SIZE {max(len(self.parameters), 1)}",
            f"#define CY_N {len(self.outputs)}",
            f"#define CY_SIZE {max(len(self.outputs), 1)}",
            f"#define CORE_INIT {init.name()}",
            f"#define CORE_STEP {step.name()}",
        ]
        for key, pick in (("SZ_ARG", "sz_arg"), ("SZ_RES", "sz_res"), ("SZ_IW", "sz_iw"), ("SZ_W", "sz_w")):
            lines.append(f"#define {key} {max(getattr(init, pick)(), getattr(step, pick)())}")
        if self.substep:
            lines.append(f"#define SUBSTEP_SLOT {s[self.substep][1]}")
        if self._noise:  # the streams: seed offset, the kinds drawn at initialization and a step
            lines.append(f"#define CW_STREAMS {len(self._noise)}")
            lines.append(f"#define CW0_SIZE {max(sum(len(a) for _, a, _ in self._noise), 1)}")
            lines.append(f"#define CW_SIZE {max(sum(len(b) for _, _, b in self._noise), 1)}")
            lines.append(f"#define SEED_SLOT {s[self.seed][1]}")
            lines.append(f"#define SEED_TYPE {_TYPE_CODE[s[self.seed][0]]}")
            offsets = ", ".join(str(o) for o, _, _ in self._noise)
            lines.append(f"static const int CW_OFFSET[] = {{{offsets}}};")
            kinds = ", ".join(f"{{{_cstr(a)}, {_cstr(b)}}}" for _, a, b in self._noise)
            lines.append(f"static const char *const CW_KINDS[][2] = {{{kinds}}};")

        def table(name: str, group: list[Var]) -> None:
            types = ", ".join(str(_TYPE_CODE[v.type]) for v in group) or "0"
            slots = ", ".join(str(s[v.name][1]) for v in group) or "0"
            lines.append(f"static const signed char {name}_TYPE[] = {{{types}}};")
            lines.append(f"static const short {name}_SLOT[] = {{{slots}}};")

        table("U", self.inputs)
        table("P", self.parameters)
        table("Y", self.outputs)

        def start(v: Var) -> float:
            return float(v.start) if v.start is not None else 0.0

        def array(decl: str, values: list[str]) -> None:
            lines.append(f"static const {decl}[] = {{{', '.join(values) or '0'}}};")

        reals = [v for v in self.variables if v.type == "Real"]
        ints = [v for v in self.variables if v.type == "Integer"]
        bools = [v for v in self.variables if v.type == "Boolean"]
        if reals:
            array("double R_START", [_c(start(v)) for v in reals])
        if ints:
            array("int32_t I_START", [str(int(start(v))) for v in ints])
        if bools:
            array("unsigned char B_START", [str(int(bool(v.start))) for v in bools])
        ranges = []
        for v in self.variables:
            if v.causality in ("parameter", "input") and v.type in ("Real", "Integer"):
                lo = -float("inf") if v.min is None else float(v.min)
                hi = float("inf") if v.max is None else float(v.max)
                ranges.append(
                    f"    {{{_TYPE_CODE[v.type]}, {s[v.name][1]}, {_c(lo)}, {_c(hi)}, "
                    f"{_cstr(v.causality)}, {_cstr(v.name)}}},"
                )
        if not ranges:
            ranges.append('    {0, -1, 0.0, 0.0, "", ""},')
        lines.append("static const Range RANGES[] = {\n" + "\n".join(ranges) + "\n};")
        real_inputs = [v for v in self.inputs if v.type == "Real"]
        lines.append(f"#define N_REAL_INPUTS {len(real_inputs)}")
        array("short REAL_INPUT_SLOTS", [str(s[v.name][1]) for v in real_inputs])
        array("char *const REAL_INPUT_NAMES", [_cstr(v.name) for v in real_inputs] or [_cstr("")])
        lines.append(f"#define N_ERRORS {len(self.errors)}")
        array("char *const ERRORS", [_cstr(e) for e in self.errors] or [_cstr("")])
        return "\n".join(lines) + "\n"

    def defines(self, token: str) -> dict[str, str]:
        """The skeleton's defines (identifier, token, slot counts, interfaces)."""
        self.slots()
        return {
            "FMI_VERSION": "2",
            "MODEL_IDENTIFIER": self.identifier,
            "INSTANTIATION_TOKEN": f'"{token}"',
            "N_REAL": str(self.counts["Real"]),
            "N_INT": str(self.counts["Integer"]),
            "N_BOOL": str(self.counts["Boolean"]),
            "N_STATES": "0",
            "N_INDICATORS": "0",
            "CS": "1",
            "HAS_STEP": "1",
        }

    def model_description(self, guid: str) -> str:
        """The modelDescription.xml, the contract of the Python twin with the skeleton's value references."""
        unknown = sorted({v.unit for v in self.variables if v.unit and v.unit not in BUILTIN_UNITS})
        if unknown:
            raise ValueError(f"{self.identifier}: units {unknown} are not in cosim.units.BUILTIN_UNITS")
        cs = (
            f'  <CoSimulation modelIdentifier="{self.identifier}" '
            'canHandleVariableCommunicationStepSize="true"\n'
            '    canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true"\n'
            '    canGetAndSetFMUstate="true" canSerializeFMUstate="true"/>'
        )
        return describe(
            self.variables,
            self.identifier,
            guid,
            self.description,
            self.step_size,
            generation_tool="cosim C FMU generator (CasADi "
            + ca.__version__
            + " code generation + fmus_src/common/cfmu)",
            co_simulation=cs,
            value_references=self.value_references(),
        )

    def generate(self, folder: Path, token: str) -> list[Path]:
        """Write the FMU's C sources into ``folder``; return them (the main file first)."""
        init, step = self.functions()
        core = f"{self.identifier}_core.c"
        cg = ca.CodeGenerator(core, {"with_header": False, "casadi_int": "long long int"})
        cg.add(init)
        cg.add(step)
        cg.generate(str(folder) + "/")
        tables = folder / f"{self.identifier}_tables.h"
        tables.write_text(self.tables(init, step))
        main = folder / f"{self.identifier}.c"
        defs = "".join(f"#define {k} {v}\n" for k, v in self.defines(token).items())
        main.write_text(
            f"/* {self.identifier}: a C FMU generated by fmus_src/common/casadi_fmu.py.\n"
            " * The numbers: CasADi's C code of the model (" + core + ");\n"
            " * the FMI layer: cosim's generic skeleton (casadi_model.c, skeleton.c).\n"
            " * Build: cc -shared -fPIC -O2 -ffp-contract=off -I<fmi2 headers> "
            + main.name
            + " -lm */\n"
            + defs
            + "#define CASADI_SYMBOL_EXPORT\n"
            f'#include "{core}"\n'
            f'#include "{tables.name}"\n'
            '#include "casadi_model.c"\n'
        )
        return [main, folder / core, tables]

    def build(self, out_dir: Path) -> Path:
        """Generate, compile and pack ``<identifier>.fmu`` into ``out_dir``."""
        with tempfile.TemporaryDirectory() as tmp:
            d = Path(tmp)
            parts = ("casadi_model.c", "casadi_model.h", "checks.h", "noise.h", "skeleton.c", "model.h")
            skeleton = [CFMU / n for n in parts]
            # the GUID: a hash of everything the FMU is made of (same sources, same GUID)
            h = hashlib.sha256()
            for f in [*self.generate(d, ""), *skeleton]:
                h.update(f.read_bytes())
            h.update(self.model_description("").encode())
            digest = h.hexdigest()
            guid = "{" + f"{digest[:8]}-{digest[8:12]}-{digest[12:16]}-{digest[16:20]}-{digest[20:32]}" + "}"
            generated = self.generate(d, guid)
            lib = compile_shared(
                [generated[0]],
                d / f"{self.identifier}{fmpy.sharedLibraryExtension}",
                include=[d, CFMU],
                flags=["-ffp-contract=off"],
            )
            return pack(
                out_dir / f"{self.identifier}.fmu",
                self.model_description(guid).encode(),
                lib,
                self.identifier,
                sources=[*generated, *skeleton],
            )


def main(core: Callable[[], Core], script_file: str) -> None:
    """Command-line entry of a C FMU folder's ``build.py`` (``--python``: build the Python twin)."""
    main_with_twin(lambda out: core().build(out), script_file)
