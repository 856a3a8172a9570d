"""The build half of the export helper: a Python FMU from a :class:`ComponentFmu`.

Writes a modelDescription with UnitDefinitions, ranges, descriptions and the real
output dependencies (pythonfmu's own builder leaves units and dependencies out and
stamps a time-based GUID); the GUID is a hash of the FMU's content and the zip has
fixed timestamps, so the same sources give the same bytes.

Usage from an FMU folder's ``build.py``::

    from fmus_src.common.python_fmu import main
    main(__file__)
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import inspect
import io
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import quoteattr

import pythonfmu

from cosim.units import BUILTIN_UNITS, Unit

from .runtime import ComponentFmu, Var

REPO = Path(__file__).resolve().parents[2]
_EPOCH = (1980, 1, 1, 0, 0, 0)
_SKIP_DIRS = {"__pycache__", ".pytest_cache", ".mypy_cache"}
#: modules of fmus_src/common used at build time only (everything else is bundled)
_BUILD_ONLY = {"python_fmu.py", "c_fmu.py", "casadi_fmu.py"}


def _find_class(script: Path) -> type[ComponentFmu]:
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    module_name = ".".join(script.relative_to(REPO).with_suffix("").parts)
    module = importlib.import_module(module_name)
    found = [
        c
        for _, c in inspect.getmembers(module, inspect.isclass)
        if issubclass(c, ComponentFmu) and c is not ComponentFmu and c.__module__ == module.__name__
    ]
    if len(found) != 1:
        raise SystemExit(f"{script}: expected exactly one ComponentFmu subclass, found {found}")
    return found[0]


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.17g}"
    return str(v)


def _unit_xml(unit: Unit) -> str:
    from cosim.units import BASE_UNITS

    attrs = " ".join(f'{b}="{e}"' for b, e in zip(BASE_UNITS, unit.exponents, strict=True) if e)
    if unit.factor != 1.0:
        attrs += f' factor="{unit.factor:.17g}"'
    if unit.offset != 0.0:
        attrs += f' offset="{unit.offset:.17g}"'
    return f"    <Unit name={quoteattr(unit.name)}><BaseUnit {attrs.strip()}/></Unit>"


def model_description(cls: type[ComponentFmu], model_identifier: str, guid: str, note: str = "") -> str:
    """Return the modelDescription.xml text of ``cls`` (``note`` is appended to its description)."""
    desc = (cls.DESCRIPTION or (inspect.getdoc(cls) or "").split("\n")[0]) + note
    state = "false" if cls.NO_STATE else "true"
    if cls.NO_STATE:
        desc += f" [no saved state: {cls.NO_STATE}]"
    return describe(
        cls.VARIABLES,
        model_identifier,
        guid,
        desc,
        cls.STEP_SIZE,
        generation_tool=f"cosim export helper (pythonfmu {pythonfmu.__version__})",
        co_simulation=(
            f'  <CoSimulation modelIdentifier="{model_identifier}" needsExecutionTool="true"\n'
            '    canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false"\n'
            f'    canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="{state}"\n'
            f'    canSerializeFMUstate="{state}"/>'
        ),
    )


def describe(
    variables: tuple[Var, ...],
    model_identifier: str,
    guid: str,
    description: str,
    step_size: float | None,
    generation_tool: str,
    co_simulation: str,
    value_references: list[int] | None = None,
) -> str:
    """Return a modelDescription.xml for ``variables`` (shared with the C FMU generator).

    ``value_references`` defaults to the variables' positions.
    """
    vrs = value_references if value_references is not None else list(range(len(variables)))
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise SystemExit(f"{model_identifier}: duplicate variable names")
    index = {v.name: i + 1 for i, v in enumerate(variables)}
    inputs = [v.name for v in variables if v.causality == "input"]
    units = sorted({v.unit for v in variables if v.unit})
    unknown = [u for u in units if u not in BUILTIN_UNITS]
    if unknown:
        raise SystemExit(f"{model_identifier}: units {unknown} are not in cosim.units.BUILTIN_UNITS")
    desc = quoteattr(description)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<fmiModelDescription fmiVersion="2.0" modelName="{model_identifier}" guid="{guid}"',
        f"  description={desc} generationTool={quoteattr(generation_tool)}",
        '  variableNamingConvention="structured">',
        co_simulation,
    ]
    if units:
        out.append("  <UnitDefinitions>")
        out.extend(_unit_xml(BUILTIN_UNITS[u]) for u in units)
        out.append("  </UnitDefinitions>")
    out.append('  <LogCategories><Category name="logStatusError"/><Category name="logAll"/></LogCategories>')
    if step_size:
        out.append(f'  <DefaultExperiment startTime="0" stepSize="{step_size:.17g}"/>')
    out.append("  <ModelVariables>")
    for i, v in enumerate(variables):
        a = f'name={quoteattr(v.name)} valueReference="{vrs[i]}" causality="{v.causality}"'
        a += f' variability="{v.resolved_variability}"'
        if v.initial:
            a += f' initial="{v.initial}"'
        if v.description:
            a += f" description={quoteattr(v.description)}"
        t = ""
        if v.type == "Real" and v.unit:
            t += f' unit="{v.unit}"'
        if v.min is not None:
            t += f' min="{_fmt(v.min)}"'
        if v.max is not None:
            t += f' max="{_fmt(v.max)}"'
        needs_start = v.causality in ("input", "parameter") or v.initial == "exact"
        if needs_start:
            start = (
                v.start
                if v.start is not None
                else {"Real": 0.0, "Integer": 0, "Boolean": False, "String": ""}[v.type]
            )
            t += f' start="{_fmt(start)}"'
        out.append(f"    <!-- {i + 1} --><ScalarVariable {a}><{v.type}{t}/></ScalarVariable>")
    out.append("  </ModelVariables>")
    out.append("  <ModelStructure>")
    outs = [v for v in variables if v.causality == "output"]
    if outs:
        out.append("    <Outputs>")
        for v in outs:
            deps = inputs if v.depends_on is None else list(v.depends_on)
            bad = [d for d in deps if d not in inputs]
            if bad:
                raise SystemExit(f"{model_identifier}: output {v.name} depends on non-inputs {bad}")
            dep = " ".join(str(index[d]) for d in deps)
            kinds = " ".join("dependent" for _ in deps)
            extra = f' dependencies="{dep}" dependenciesKind="{kinds}"' if deps else ' dependencies=""'
            out.append(f'      <Unknown index="{index[v.name]}"{extra}/>')
        out.append("    </Outputs>")
        calc = [v for v in outs if v.initial == "calculated"]
        if calc:
            out.append("    <InitialUnknowns>")
            out.extend(f'      <Unknown index="{index[v.name]}"/>' for v in calc)
            out.append("    </InitialUnknowns>")
    out.append("  </ModelStructure>")
    out.append("</fmiModelDescription>")
    return "\n".join(out) + "\n"


_PROBE = """
import json, sys
sys.path.insert(0, sys.argv[1])
import pythonfmu
before = set(sys.modules)
import importlib
importlib.import_module(sys.argv[2])
print(json.dumps(sorted({m.split(".")[0] for m in set(sys.modules) - before})))
"""


def requirements(module: str) -> list[tuple[str, str]]:
    """The third-party packages ``module`` imports: (import name, requirement), the range from pyproject.toml.

    Found by importing the module in a fresh interpreter (so nothing the build itself
    imports counts) and mapping the new top-level modules to their distributions.
    """
    import importlib.metadata
    import json
    import re
    import subprocess
    import tomllib

    out = subprocess.run(
        [sys.executable, "-c", _PROBE, str(REPO), module], capture_output=True, text=True, check=True
    ).stdout
    modules = json.loads(out.strip().splitlines()[-1])
    dists = importlib.metadata.packages_distributions()
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    specs = {}
    groups = [project["dependencies"], *project.get("optional-dependencies", {}).values()]
    for spec in (s for group in groups for s in group):
        name = re.split(r"[<>=!~ \[;]", spec, maxsplit=1)[0]
        specs[re.sub(r"[-_.]+", "-", name).lower()] = spec
    found: dict[str, str] = {}
    for m in modules:
        if m in sys.stdlib_module_names or m.startswith("_") or m in ("components", "fmus_src", "pythonfmu"):
            continue
        for dist in dists.get(m, []):
            key = re.sub(r"[-_.]+", "-", dist).lower()
            if key == "pythonfmu":
                continue
            found.setdefault(m, specs.get(key, f"{dist}=={importlib.metadata.version(dist)}"))
    return sorted(found.items(), key=lambda kv: kv[1].lower())


def _files(root: Path, arc_prefix: str) -> list[tuple[str, Path]]:
    out = []
    for p in sorted(root.rglob("*")):
        if p.is_file() and not (set(p.relative_to(root).parts) & _SKIP_DIRS) and p.suffix != ".pyc":
            out.append((f"{arc_prefix}/{p.relative_to(root).as_posix()}", p))
    return out


def _guard() -> bytes:
    """Compile the guard in front of PythonFMU's exporter (``pyfmu_guard.c``); return its bytes."""
    import tempfile

    from .c_fmu import compile_shared

    with tempfile.TemporaryDirectory() as tmp:
        lib = compile_shared([REPO / "fmus_src/common/pyfmu_guard.c"], Path(tmp) / "guard.so", link=["-ldl"])
        return lib.read_bytes()


def _shim(mid: str, module: str, cls: str, needs: tuple[tuple[str, str], ...]) -> str:
    """Return the slave module PythonFMU loads: it never fails to import.

    A missing package, an adapter that cannot be imported or a model that cannot be built
    (a bad resource) leaves an instance that says why, on stderr and through the FMI logger,
    and fails every call with that message (fmi2Error), in any master: a failed
    instantiation must not crash the master that goes on calling it.
    """
    return (
        f'"""PythonFMU entry point of {mid}: the model is {module}.{cls}."""\n\n'
        "import importlib.util\n"
        "import sys\n\n"
        "from pythonfmu import Fmi2Slave\n"
        "from pythonfmu.enums import Fmi2Status\n\n"
        f"_REQUIRES = {needs!r}\n"
        "_MISSING = [req for mod, req in _REQUIRES if importlib.util.find_spec(mod) is None]\n"
        "_PROBLEM = None\n"
        "if _MISSING:\n"
        "    _PROBLEM = (\n"
        f'        "FMU \'{mid}\' needs the Python packages " + ", ".join(_MISSING)\n'
        '        + f", which the Python running it ({sys.executable}, "\n'
        '        f"{sys.version.split()[0]}) does not have: "\n'
        '        "install them with pip install -r <the FMU\'s resources folder>/requirements.txt"\n'
        "    )\n"
        "else:\n"
        "    try:\n"
        f"        from {module} import {cls} as _Model\n"
        "    except Exception as e:  # an adapter that cannot be imported\n"
        f'        _PROBLEM = f"FMU \'{mid}\' cannot import its model ({module}): "\n'
        '        _PROBLEM += f"{type(e).__name__}: {e}"\n\n\n'
        f"class {mid}(Fmi2Slave):\n"
        '    """Marker for PythonFMU\'s loader (it instantiates the subclass with the longest MRO)."""\n\n'
        "    def do_step(self, current_time, step_size):\n"
        "        return False\n\n\n"
        "def _say(problem):\n"
        f"    if not getattr(sys, '_cosim_said_{mid}', False):  # once, however often it is imported\n"
        f"        setattr(sys, '_cosim_said_{mid}', True)\n"
        f'        print(f"[{mid}] {{problem}}", file=sys.stderr, flush=True)\n\n\n'
        "def _refuse(name):\n"
        "    # no exception: PythonFMU would release the instance, and the master's next call crash;\n"
        "    # the error status logged makes cosim's guard (pyfmu_guard.c) fail this call and the rest\n"
        "    def call(self, *args, **kwargs):  # (the problem was logged once, as the instance was made)\n"
        "        if name.startswith('get_'):\n"
        "            return [0] * len(args[0]) if args else []\n"
        "        return False if name == 'do_step' else None\n"
        "    return call\n\n\n"
        "_CALLS = ('setup_experiment', 'enter_initialization_mode', 'exit_initialization_mode', 'do_step',\n"
        "          'terminate', 'get_real', 'get_integer', 'get_boolean', 'get_string', 'set_real',\n"
        "          'set_integer', 'set_boolean', 'set_string', '_get_fmu_state', '_set_fmu_state')\n\n"
        "if _PROBLEM is not None:\n"
        "    _say(_PROBLEM)\n\n"
        f"    class _Unavailable({mid}):\n"
        '        """The FMU could not be loaded: every call fails, saying why."""\n\n'
        "        def __init__(self, **kwargs):\n"
        "            super().__init__(**kwargs)\n"
        "            self._cosim_problem = _PROBLEM\n"
        "            self.log(_PROBLEM, Fmi2Status.fatal)\n\n"
        "    for _name in _CALLS:\n"
        "        setattr(_Unavailable, _name, _refuse(_name))\n"
        "else:\n\n"
        "    class _Guarded(_Model):\n"
        '        """The model; if it cannot be built (a bad resource), an instance that says why."""\n\n'
        "        def __init__(self, **kwargs):\n"
        "            try:\n"
        "                super().__init__(**kwargs)\n"
        "            except Exception as e:\n"
        "                problem = f\"FMU '" + mid + "' cannot be instantiated: {type(e).__name__}: {e}\"\n"
        "                _say(problem)\n"
        "                Fmi2Slave.__init__(self, **kwargs)\n"
        "                self._cosim_problem = problem\n"
        "                self.log(problem, Fmi2Status.fatal)\n"
        "                for name in _CALLS:\n"
        "                    setattr(self, name, _refuse(name).__get__(self))\n"
    )


def build(
    script: Path,
    out_dir: Path,
    model_identifier: str | None = None,
    packages: tuple[str, ...] = ("components",),
) -> Path:
    """Build the FMU of the :class:`ComponentFmu` in ``script`` into ``out_dir``.

    Parameters
    ----------
    script
        The adapter module (``fmus_src/<name>/<name>.py``).
    out_dir
        Where ``<model_identifier>.fmu`` is written.
    model_identifier
        Defaults to the script's stem; must be unique among FMUs used together.
    packages
        Repository packages bundled into the FMU's resources, besides the export
        helper's runtime.
    """
    script = script.resolve()
    cls = _find_class(script)
    mid = model_identifier or script.stem
    rel = script.relative_to(REPO)
    module = ".".join(rel.with_suffix("").parts)
    # PythonFMU 0.7 instantiates the subclass of Fmi2Slave with the longest MRO among the
    # slave module's members (the adapter class). Its loader also needs a class defined
    # in the slave module itself ("class X(Fmi2Slave):"): without one, the second
    # instance of the FMU in a process fails to instantiate (found by test, 0.7.0).
    needs = requirements(module)
    # the shim checks the requirements first, so that a missing package is one clear message
    # (PythonFMU logs the exception of a failed instantiation as a Fatal status)
    shim = _shim(mid, module, cls.__name__, tuple(needs))
    entries: list[tuple[str, bytes]] = []
    slave_module = f"cosim_slave_{mid}"  # unique, so it never collides with an adapter module
    entries.append((f"resources/{slave_module}.py", shim.encode()))
    reqs = "".join(f"{req}\n" for _, req in needs)
    entries.append(
        (
            "resources/requirements.txt",
            (
                f"# Python packages FMU '{mid}' needs in the interpreter that runs it (PythonFMU embeds the\n"
                "# host's Python 3): pip install -r requirements.txt\n" + reqs
            ).encode(),
        )
    )
    entries.append(("resources/slavemodule.txt", slave_module.encode()))
    # fmus_src is a namespace package (no __init__.py) so that several FMUs' resources
    # folders on sys.path each contribute their own adapter module.
    entries.append((f"resources/{rel.as_posix()}", script.read_bytes()))
    for f in sorted((REPO / "fmus_src/common").glob("*.py")):
        if f.name not in _BUILD_ONLY:
            entries.append((f"resources/fmus_src/common/{f.name}", f.read_bytes()))
    pyfmu = Path(pythonfmu.__file__).parent
    for p in sorted(pyfmu.glob("*.py")):
        entries.append((f"resources/pythonfmu/{p.name}", p.read_bytes()))
    for pkg in packages:
        for arc, p in _files(REPO / pkg, f"resources/{pkg}"):
            entries.append((arc, p.read_bytes()))
    for f in sorted((pyfmu / "resources" / "binaries").rglob("*")):
        if f.suffix in (".so", ".dll", ".dylib"):
            rel = f.relative_to(pyfmu / "resources" / "binaries")
            if f.suffix == ".so":  # behind cosim's guard (fmus_src/common/pyfmu_guard.c)
                entries.append((f"binaries/{rel.parent.as_posix()}/{mid}_pythonfmu.so", f.read_bytes()))
                entries.append((f"binaries/{rel.parent.as_posix()}/{mid}.so", _guard()))
            else:
                entries.append((f"binaries/{rel.parent.as_posix()}/{mid}{f.suffix}", f.read_bytes()))
    requires = "; ".join(req for _, req in needs) or "nothing beyond the standard library"
    md_note = f" [a Python FMU (PythonFMU): needs Python 3 with {requires}; resources/requirements.txt]"
    h = hashlib.sha256()
    h.update(model_description(cls, mid, "", md_note).encode())
    for arc, data in entries:
        h.update(arc.encode() + b"\0" + hashlib.sha256(data).digest())
    guid = "{" + h.hexdigest()[:32] + "}"
    entries.insert(0, ("modelDescription.xml", model_description(cls, mid, guid, md_note).encode()))
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{mid}.fmu"
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for arc, data in entries:
            info = zipfile.ZipInfo(arc, _EPOCH)
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, data)
    target.write_bytes(buf.getvalue())
    return target


def main(script_file: str, model_identifier: str | None = None) -> None:
    """Command-line entry used by each ``fmus_src/<name>/build.py``."""
    ap = argparse.ArgumentParser(description=f"Build the FMU of {Path(script_file).parent.name}")
    ap.add_argument("--out", type=Path, default=REPO / "build" / "fmus")
    args = ap.parse_args()
    script = Path(script_file).resolve().parent / f"{Path(script_file).resolve().parent.name}.py"
    path = build(script, args.out, model_identifier)
    print(path)


def main_with_twin(make: Callable[[Path], Path], script_file: str) -> None:
    """Command-line entry of a C FMU folder's ``build.py``: ``make(out_dir)`` builds the FMU
    (``--python``: build the Python twin instead)."""
    folder = Path(script_file).resolve().parent
    ap = argparse.ArgumentParser(description=f"Build the C FMU {folder.name}")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "build" / "fmus")
    ap.add_argument(
        "--python",
        action="store_true",
        help=f"build the Python FMU of {folder.name}/{folder.name}.py instead (the reference twin)",
    )
    args = ap.parse_args()
    if args.python:
        print(build(folder / f"{folder.name}.py", args.out))
    else:
        print(make(args.out))
