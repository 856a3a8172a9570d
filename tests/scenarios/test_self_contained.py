"""Our FMUs are self-contained: nothing is compiled, cached or written on the host at run time,
and a Python FMU says which packages it needs, in its files and when they are missing."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from conftest import REPO

from cosim.cli.build import pack_scenario
from fmus_src.common.c_fmu import compile_shared


def test_grasp_runs_with_cc_unusable_and_leaves_home_and_cache_untouched(tmp_path, product_fmus):
    fmu_dir = next(iter(product_fmus.values())).parent
    ssp = pack_scenario(REPO / "scenarios" / "grasp", fmu_dir, tmp_path / "grasp.ssp")
    home, cache, work = tmp_path / "home", tmp_path / "cache", tmp_path / "work"
    for d in (home, cache, work):
        d.mkdir()
    env = dict(os.environ, CC="/nonexistent/cc", HOME=str(home), XDG_CACHE_HOME=str(cache))
    env.pop("COSIM_NO_SUPERVISE", None)
    proc = subprocess.run(
        [sys.executable, "-m", "cosim.cli.main", "run", str(ssp), "-o", str(work / "g.mcap")],
        capture_output=True,
        text=True,
        env=env,
        cwd=work,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = json.loads((work / "g.summary.json").read_text())
    assert summary["success"] and summary["object_in_basket"]
    assert list(home.rglob("*")) == [] and list(cache.rglob("*")) == []
    assert sorted(p.name for p in work.iterdir()) == ["g.mcap", "g.summary.json"]
    assert "compil" not in (proc.stdout + proc.stderr).lower()
    # and none of the C FMUs even contains a Python file or a resources folder to write in
    for name in ("thrusters", "hydrodynamics", "ins", "vehicle_controller", "allocation", "ocean"):
        with zipfile.ZipFile(product_fmus[name]) as z:
            assert not [n for n in z.namelist() if n.startswith("resources/") or n.endswith(".py")]


@pytest.mark.parametrize(("name", "needs"), [("camera", "scipy>=1.11,<2"), ("arm", "pybullet>=3.2.6,<3.3")])
def test_a_python_fmu_declares_its_requirements(product_fmus, name, needs):
    with zipfile.ZipFile(product_fmus[name]) as z:
        reqs = z.read("resources/requirements.txt").decode()
        md = z.read("modelDescription.xml").decode()
    lines = [x for x in reqs.splitlines() if x and not x.startswith("#")]
    assert needs in lines and any(x.startswith("numpy") for x in lines)
    assert "resources/requirements.txt" in md and needs.replace("<", "&lt;").replace(">", "&gt;") in md


def _base_python() -> Path:
    base = Path(sys.base_prefix) / "bin" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    return base if base.exists() else Path(sys.base_prefix) / "bin" / "python3"


def test_a_missing_package_is_one_clear_message_at_instantiation(tmp_path, product_fmus):
    # a C program loads the arm FMU: PythonFMU embeds the host's base Python, not our
    # virtual environment (as in libcosim), and there pybullet is not installed
    base = _base_python()
    if subprocess.run([str(base), "-c", "import pybullet"], capture_output=True).returncode == 0:
        pytest.skip("the base interpreter has pybullet installed")
    # the host links libpython, as a Python-embedding master does (PythonFMU's binary expects
    # the interpreter's symbols in the process)
    import sysconfig

    import fmpy

    libdir = sysconfig.get_config_var("LIBDIR")
    ver = sysconfig.get_config_var("LDVERSION")
    harness = compile_shared(
        [REPO / "tests/fmus/c/fmu_instantiate.c"],
        tmp_path / "probe",
        link=["-ldl", f"-L{libdir}", "-Wl,--no-as-needed", f"-lpython{ver}", f"-Wl,-rpath,{libdir}"],
        executable=True,
    )
    unpacked = Path(fmpy.extract(str(product_fmus["arm"])))
    md = fmpy.read_model_description(str(product_fmus["arm"]))
    lib = unpacked / "binaries" / fmpy.platform / f"arm{fmpy.sharedLibraryExtension}"
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME")}
    proc = subprocess.run(
        [str(harness), str(lib), md.guid, (unpacked / "resources").as_uri()],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert proc.returncode == 4  # fmi2Instantiate returned NULL
    messages = [line for line in proc.stdout.splitlines() if "needs the Python packages" in line]
    assert len(messages) == 1, proc.stdout
    assert "FMU 'arm' needs the Python packages pybullet>=3.2.6,<3.3" in messages[0]
    assert "requirements.txt" in messages[0]
