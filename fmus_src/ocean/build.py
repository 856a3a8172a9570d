"""Build ocean.fmu in C: components.ocean (TEOS-10 tables, current, turbulence) in ocean.c on
the generic FMI layer (fmus_src/common/cfmu/skeleton.c), with the contract of the Python FMU
in ocean.py, its reference twin (``--python`` builds that one instead): the same variables,
and the same numbers from the same seed (tests/fmus/test_c_fmus.py).

TEOS-10 is the GSW C library, the one the Python ``gsw`` package binds: its sources are taken
from the sdist of the gsw release installed here (PyPI, checked against the digest PyPI
publishes; cached in build/cache), so the C FMU and its twin compute with the same code.
Without network, point ``COSIM_GSW_SDIST`` at a downloaded ``gsw-<version>.tar.gz``.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import sys
import tarfile
import tempfile
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))

from components.ocean import GIBBS_FIT_LIMIT_DBAR, M2_PERIOD, MAX_DEPTH, OceanParams  # noqa: E402
from fmus_src.common import c_model  # noqa: E402
from fmus_src.common.casadi_fmu import Core, _c  # noqa: E402
from fmus_src.ocean.ocean import OceanFmu  # noqa: E402

GSW_FILES = (
    "gsw_oceanographic_toolbox.c",
    "gsw_saar.c",
    "gsw_saar_data.h",
    "gsw_internal_const.h",
    "gswteos-10.h",
)


def gsw_sources(cache: Path = REPO / "build" / "cache") -> Path:
    """Return the folder of the GSW C library's sources of the installed gsw release (fetched once)."""
    version = importlib.metadata.version("gsw")
    target = cache / f"gsw-{version}" / "c_gsw"
    if all((target / f).is_file() for f in GSW_FILES):
        return target
    local = os.environ.get("COSIM_GSW_SDIST")
    with tempfile.TemporaryDirectory() as tmp:
        if local:
            sdist = Path(local)
        else:
            sdist = Path(tmp) / f"gsw-{version}.tar.gz"
            try:
                # PyPI's simple index (PEP 691, what pip reads): the sdist's address and digest
                index = urllib.request.Request(
                    "https://pypi.org/simple/gsw/", headers={"Accept": "application/vnd.pypi.simple.v1+json"}
                )
                with urllib.request.urlopen(index, timeout=60) as r:
                    files = json.load(r)["files"]
                entry = next(f for f in files if f["filename"] == f"gsw-{version}.tar.gz")
                with urllib.request.urlopen(entry["url"], timeout=300) as r:
                    data = r.read()
            except (OSError, StopIteration, KeyError, ValueError) as e:
                raise SystemExit(
                    f"fmus_src/ocean/build.py: could not fetch the GSW C library's sources (the sdist "
                    f"gsw-{version}.tar.gz) from PyPI: {e}. The C ocean compiles TEOS-10 from them; "
                    "download that file and set COSIM_GSW_SDIST to its path, then build again."
                ) from None
            if hashlib.sha256(data).hexdigest() != entry["hashes"]["sha256"]:
                raise SystemExit(
                    f"fmus_src/ocean/build.py: gsw-{version}.tar.gz does not match PyPI's sha256"
                )
            sdist.write_bytes(data)
        with tarfile.open(sdist) as tar:
            members = {
                Path(m.name).name: m for m in tar.getmembers() if "/src/c_gsw/" in m.name and m.isfile()
            }
            missing = [f for f in GSW_FILES if f not in members]
            if missing:
                raise SystemExit(f"fmus_src/ocean/build.py: {sdist} has no src/c_gsw/{missing[0]}")
            target.mkdir(parents=True, exist_ok=True)
            for f in GSW_FILES:
                src = tar.extractfile(members[f])
                assert src is not None
                (target / f).write_bytes(src.read())
    return target


def core() -> Core:
    """The FMU's variables, slots and description (the numbers are ocean.c's, not CasADi's)."""
    return c_model.core_of(
        "ocean",
        OceanFmu,
        "Sea pressure, density, temperature, salinity, sound speed, gravity and current "
        "(C: TEOS-10 by the GSW C library)",
    )


def constants() -> list[str]:
    """The profile's knots and the model's constants (components.ocean's), for ocean.c."""
    p = OceanParams()
    lines = []
    for name, knots in (("TEMP", p.temperature_knots), ("SAL", p.salinity_knots)):
        lines.append(f"#define N_{name}_KNOTS {len(knots)}")
        lines.append(f"static const double {name}_Z[] = {{{', '.join(_c(z) for z, _ in knots)}}};")
        lines.append(f"static const double {name}_V[] = {{{', '.join(_c(x) for _, x in knots)}}};")
    for name, x in (
        ("OCEAN_ADIABATIC_GRADIENT", p.adiabatic_gradient),
        ("OCEAN_GRID_STEP", p.grid_step),
        ("OCEAN_MAX_DEPTH", MAX_DEPTH),
        ("OCEAN_M2_PERIOD", M2_PERIOD),
        ("OCEAN_GIBBS_FIT_LIMIT_DBAR", float(GIBBS_FIT_LIMIT_DBAR)),
    ):
        lines.append(f"#define {name} {_c(x)}")
    lines.append(f"#define OCEAN_MAX_POINTS {int(MAX_DEPTH / p.grid_step) + 4}")
    return lines


def build(out_dir: Path) -> Path:
    """Compile ocean.c with the GSW C library on the FMI layer; pack ``ocean.fmu`` into ``out_dir``."""
    gsw = gsw_sources()
    return c_model.build(
        core(),
        HERE / "ocean.c",
        out_dir,
        constants(),
        sources=[gsw / "gsw_oceanographic_toolbox.c", gsw / "gsw_saar.c"],
        include=[gsw],
        salt="gsw " + importlib.metadata.version("gsw"),
    )


if __name__ == "__main__":
    c_model.main(build, __file__)
