"""Shared fixtures: the test FMUs, built once per session from tests/fmus."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))
sys.path.insert(0, str(Path(__file__).resolve().parent))

# `cosim run` forks a supervisor; in-process CLI tests read its output through capsys, which a
# forked child would write past. The supervision tests run `cosim` as a subprocess without it.
os.environ.setdefault("COSIM_NO_SUPERVISE", "1")

PY_MODELS = ["integrator", "counter", "thermal_source", "thermal_sink", "raiser", "ranged"]


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build every test FMU (pythonfmu ones and C ones, compiled here) into a temp folder."""
    from fmus_src.common.c_fmu import build_c_fmu, compile_shared, pack
    from fmus_src.common.python_fmu import build

    out = tmp_path_factory.mktemp("fmus")
    paths = {}
    for name in PY_MODELS:
        paths[name] = build(REPO / "tests/fmus/models" / name / f"{name}.py", out, packages=())
    lin = REPO / "fmus_src/linear"
    paths["linear"] = build_c_fmu(lin, "linear", [lin / "linear.c"], out)
    c = REPO / "tests/fmus/c"
    stubs = REPO / "fmus_src/common/fmi3_stubs.c"
    lib = compile_shared([c / "linear3.c", stubs], out / "linear3.so")
    paths["linear3"] = pack(out / "linear3.fmu", (c / "linear3.xml").read_bytes(), lib, "linear3", 3)
    lib1 = compile_shared([c / "linear1.c"], out / "linear1.so")
    paths["linear1"] = pack(out / "linear1.fmu", (c / "linear1.xml").read_bytes(), lib1, "linear1", 1)
    return paths


#: the Python FMUs of the mission
PRODUCT_FMUS = [
    "ocean",
    "compression",
    "imu",
    "dvl",
    "pressure_sensor",
    "usbl",
    "hil_thrusters",
    "allocation_pinv",
    "arm_controller",
    "arm",
    "camera",
    "mission",
]


#: the mission's C FMUs generated from CasADi (fmus_src/common/casadi_fmu.py)
C_FMUS = ["thrusters", "hydrodynamics", "ins", "vehicle_controller"]


def build_module(name: str):  # type: ignore[no-untyped-def]
    """Import ``fmus_src/<name>/build.py`` as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"{name}_build", REPO / f"fmus_src/{name}/build.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def python_twins(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The Python FMUs the C FMUs were generated beside (fmus_src/<name>/<name>.py), for comparison."""
    from fmus_src.common.python_fmu import build

    out = tmp_path_factory.mktemp("python_twins")
    return {n: build(REPO / "fmus_src" / n / f"{n}.py", out) for n in C_FMUS}


@pytest.fixture(scope="session")
def product_fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The mission's FMUs, built from fmus_src into a temp folder."""
    from fmus_src.common.python_fmu import build

    out = tmp_path_factory.mktemp("product_fmus")
    fmus = {n: build(REPO / "fmus_src" / n / f"{n}.py", out) for n in PRODUCT_FMUS}
    for name in ("allocation", "supplier_thrusters", *C_FMUS):
        module = build_module(name)
        fmus[name] = module.core().build(out) if name in C_FMUS else module.build(out)
    from fmus_src.common.c_fmu import build_c_fmu

    g = REPO / "fmus_src/pressure_gauge"
    fmus["pressure_gauge"] = build_c_fmu(
        g, "pressure_gauge", [g / "pressure_gauge.c", REPO / "fmus_src/common/fmi3_stubs.c"], out, 3
    )
    return fmus


@pytest.fixture(scope="session")
def cfmu(tmp_path_factory: pytest.TempPathFactory):
    """Build (once) a C test model of tests/fmus/c/models: ``cfmu("bouncing_ball", 3, cs=False)``."""
    from fmus.cmodels import build

    out = tmp_path_factory.mktemp("cfmus")
    built: dict[tuple[str, int, bool, bool, str], Path] = {}

    def get(name: str, version: int = 2, *, me: bool = True, cs: bool = True, **kw: object) -> Path:
        key = (name, version, me, cs, repr(sorted(kw.items())))
        if key not in built:
            tag = f"_{version}{'me' if me else ''}{'cs' if cs else ''}_{len(built)}"
            built[key] = build(name, out, version, me=me, cs=cs, tag=tag, **kw)  # type: ignore[arg-type]
        return built[key]

    return get


# -- ending the test process ----------------------------------------------------------------
# The tests run Python FMUs (pythonfmu) in this process, and pythonfmu's exporter library can
# corrupt the heap in its destructors at interpreter exit ("corrupted double-linked list",
# seen after complete, passing sessions; issue 13). `cosim run` contains it (a supervised
# child that ends with os._exit); the test process ends the same way, once every plugin has
# finished and the report is printed, with pytest's exit status.
_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    if _EXIT_STATUS and not hasattr(config, "workerinput"):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
