"""Shared fixtures: the test FMUs and the product's FMUs, built once per test session.

The suite runs in parallel (pytest-xdist, ``make test``): every fixture that builds
FMUs builds them once for all workers, under a file lock, into a folder the workers share.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import sys
from collections.abc import Iterator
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


def shared_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The session's temporary folder that every pytest-xdist worker sees."""
    base = tmp_path_factory.getbasetemp()
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


@contextlib.contextmanager
def locked(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (a lock file): one worker builds, the others wait."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def built_once(tmp_path_factory: pytest.TempPathFactory, name: str, build) -> dict[str, Path]:  # type: ignore[no-untyped-def]
    """Run ``build(folder) -> {name: path}`` once per session for every worker; return its result."""
    root = shared_dir(tmp_path_factory)
    done = root / f"{name}.json"
    with locked(root / f"{name}.lock"):
        if not done.exists():
            folder = root / name
            folder.mkdir(exist_ok=True)
            paths = build(folder)
            done.write_text(json.dumps({k: str(v) for k, v in paths.items()}))
    return {k: Path(v) for k, v in json.loads(done.read_text()).items()}


@pytest.fixture(scope="session")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Build every test FMU (pythonfmu ones and C ones, compiled here) into a temp folder."""

    def build_all(out: Path) -> dict[str, Path]:
        from fmus_src.common.c_fmu import build_c_fmu, compile_shared, pack
        from fmus_src.common.python_fmu import build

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

    return built_once(tmp_path_factory, "fmus", build_all)


#: the mission's C FMUs with a Python twin (generated from CasADi by fmus_src/common/casadi_fmu.py;
#: the ocean, the USBL and the arm controller written in C on the same FMI layer)
C_FMUS = [
    "thrusters", "hydrodynamics", "ins", "vehicle_controller",
    "imu", "dvl", "pressure_sensor", "ocean", "usbl", "arm_controller",
]  # fmt: skip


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

    def build_all(out: Path) -> dict[str, Path]:
        from fmus_src.common.python_fmu import build

        return {n: build(REPO / "fmus_src" / n / f"{n}.py", out) for n in C_FMUS}

    return built_once(tmp_path_factory, "python_twins", build_all)


@pytest.fixture(scope="session")
def product_fmus() -> dict[str, Path]:
    """The product's FMUs, as ``cosim build`` makes them into build/fmus (from the current sources).

    The build is incremental (a folder is rebuilt when one of its sources is newer than its
    FMU), so after ``make fmus`` this costs nothing; it is locked against the other workers.
    """
    from cosim.cli.build import build_fmus

    out = REPO / "build" / "fmus"
    with locked(REPO / "build" / ".fmus.lock"):
        built = build_fmus(REPO / "fmus_src", out, [REPO / "components", REPO / "fmus_src" / "common"])
    return {p.stem: p for p in built}


@pytest.fixture(scope="session")
def cfmu(tmp_path_factory: pytest.TempPathFactory):
    """Build (once) a C test model of tests/fmus/c/models: ``cfmu("bouncing_ball", 3, cs=False)``."""
    from fmus.cmodels import build

    out = shared_dir(tmp_path_factory) / "cfmus"

    def get(name: str, version: int = 2, *, me: bool = True, cs: bool = True, **kw: object) -> Path:
        key = repr((name, version, me, cs, sorted(kw.items())))
        digest = hashlib.sha256(key.encode()).hexdigest()[:10]
        tag = f"_{version}{'me' if me else ''}{'cs' if cs else ''}_{digest}"
        target = out / f"{name}{tag}.fmu"
        with locked(out / f"{name}{tag}.lock"):
            if not target.exists():
                built = build(name, out, version, me=me, cs=cs, tag=tag, **kw)  # type: ignore[arg-type]
                assert built == target, (built, target)
        return target

    return get


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test under tests/scenarios as ``mission`` (a whole scenario runs), and group
    the tests that share a module's fixture (a scenario run) on one pytest-xdist worker
    (``--dist loadgroup``): the run happens once, and every other test goes where there is room.
    """
    scenarios = REPO / "tests" / "scenarios"
    for item in items:
        if scenarios in Path(str(item.path)).parents:
            item.add_marker(pytest.mark.mission)
        info = getattr(item, "_fixtureinfo", None)
        defs = info.name2fixturedefs.values() if info is not None else []
        if any(d.scope in ("module", "class", "package") for fd in defs for d in fd):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))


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
