"""Our FMUs in the masters others use: NTNU's ecos (ecospy) and OSP's libcosim (libcosimpy).

The grasp runs to ``done`` with the starfish in the basket in ecos, and its OSP export in
libcosim; with a package missing (SciPy hidden from the interpreter that runs the camera
FMU) each master reports the camera's instantiation failure by name and ends its run
without a crash or a corrupted heap (each in a process of its own, so that a crash shows).
"""

import ctypes.util
import subprocess
import sys

import pytest
from conftest import REPO

from cosim.cli.build import pack_scenario
from cosim.cli.main import main

TBB = REPO / ".venv" / "peers" / "usr" / "lib" / "x86_64-linux-gnu"
HIDE_SCIPY = (
    "import importlib.util\n"
    "_find = importlib.util.find_spec\n"
    "importlib.util.find_spec = lambda n, p=None: None if n.split('.')[0] == 'scipy' else _find(n, p)\n"
)


@pytest.fixture(scope="module")
def grasp_ssp(tmp_path_factory, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    return pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path_factory.mktemp("m") / "grasp.ssp")


def _ecos_env() -> dict[str, str]:
    import os

    if not ctypes.util.find_library("tbb") and not (TBB / "libtbb.so.12").exists():
        pytest.fail("ecos needs Intel TBB (libtbb12): `python tools/peers.py .venv/peers` fetches it (make)")
    return {**os.environ, "LD_LIBRARY_PATH": f"{TBB}:{os.environ.get('LD_LIBRARY_PATH', '')}"}


def _run(script: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-c", script]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)


ECOS_GRASP = """
import sys
from ecospy import EcosSimulation
with EcosSimulation(step_size=0.1, ssp_path=sys.argv[1] if len(sys.argv) > 1 else {ssp!r}) as sim:
    assert sim.init(start_time=0.0, parameter_set="grasp")
    while sim.get_time() < 200:
        sim.step(100)
        if sim.get_bool("mission::finished"):
            break
    print("done", sim.get_bool("mission::done"), "basket", sim.get_bool("arm::in_basket"))
    sim.terminate()
print("ended")
"""


def test_the_grasp_runs_to_done_in_ecos_and_ecos_ends_cleanly(grasp_ssp):
    p = _run(ECOS_GRASP.format(ssp=str(grasp_ssp)), _ecos_env())
    assert p.returncode == 0, p.stderr[-2000:]
    assert "done True basket True" in p.stdout and "ended" in p.stdout
    assert "corrupted" not in p.stderr


def test_a_failed_instantiation_is_named_in_ecos_without_a_crash(grasp_ssp):
    script = HIDE_SCIPY + f"""
from ecospy import EcosSimulation
with EcosSimulation(step_size=0.1, ssp_path={str(grasp_ssp)!r}) as sim:
    sim.init(start_time=0.0, parameter_set="grasp")
    sim.step(3)
print("ended")
"""
    p = _run(script, _ecos_env())
    assert p.returncode == 0, p.stderr[-2000:]  # no SIGSEGV (it was in fmi2SetupExperiment)
    assert "ended" in p.stdout
    assert "FMU 'camera' needs the Python packages scipy" in p.stderr
    assert "corrupted" not in p.stderr


def test_a_failed_instantiation_is_named_in_libcosim_without_a_crash(grasp_ssp):
    script = HIDE_SCIPY + f"""
from libcosimpy.CosimExecution import CosimExecution
try:
    CosimExecution.from_ssp_file({str(grasp_ssp)!r})
    print("created")
except AssertionError as e:
    print("refused:", e)
print("ended")
"""
    p = _run(script)
    assert p.returncode == 0, p.stderr[-2000:]  # not an abort from a thread of libcosim's
    assert "refused" in p.stdout and "ended" in p.stdout
    assert "fmi2Instantiate failed: FMU 'camera' needs the Python packages scipy" in p.stderr


def test_a_failed_instantiation_is_named_in_cosim(grasp_ssp, tmp_path):
    script = HIDE_SCIPY + (
        "import sys\nfrom cosim.cli.main import main\n"
        f"sys.exit(main(['run', {str(grasp_ssp)!r}, '--no-supervise', '--no-scene', '-o', "
        f"{str(tmp_path / 'g.mcap')!r}]))\n"
    )
    p = _run(script)
    assert p.returncode in (1, 3), (p.returncode, p.stderr[-1500:])
    assert "camera" in p.stderr and "scipy" in p.stderr


def test_the_exported_grasp_runs_to_done_in_libcosim(grasp_ssp, tmp_path):
    out = tmp_path / "osp"
    assert main(["export-osp", str(grasp_ssp), str(out)]) == 0
    script = f"""
from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimObserver import CosimObserver
log_output_level(CosimLogLevel.ERROR)
ex = CosimExecution.from_osp_config_file({str(out / 'OspSystemStructure.xml')!r})
index = {{s.name.decode(): s.index for s in ex.slave_infos()}}
ref = lambda c, n: next(v.reference for v in ex.slave_variables(index[c]) if v.name.decode() == n)
obs = CosimObserver.create_last_value()
ex.add_observer(obs)
t = 0
while t < 300:
    t += 10
    ex.simulate_until(int(t * 1e9))
    if obs.last_boolean_values(index["mission"], [ref("mission", "finished")])[0]:
        break
print("done", obs.last_boolean_values(index["mission"], [ref("mission", "done")])[0],
      "basket", obs.last_boolean_values(index["arm"], [ref("arm", "in_basket")])[0])
"""
    p = _run(script)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "done True basket True" in p.stdout



