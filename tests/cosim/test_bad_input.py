"""Each kind of bad input gives a clear message and the documented exit code."""

import shutil
import zipfile

import pytest
from support import Comp, connection_xml, make_ssp, ssd_text

from cosim.cli.main import main
from cosim.observers import read_mcap


def run_cli(capsys, *args):
    code = main(list(map(str, args)))
    out = capsys.readouterr()
    return code, out.out + out.err


def thermal_ssp(tmp_path, fmus, conns=None, comps=None, name="th"):
    comps = comps or [Comp("src", "thermal_source"), Comp("dst", "thermal_sink")]
    conns = conns if conns is not None else [connection_xml("src.T", "dst.T_in")]
    return make_ssp(
        tmp_path / name,
        ssd_text("thermal", comps, conns, stop=0.5),
        {"thermal_source": fmus["thermal_source"], "thermal_sink": fmus["thermal_sink"]},
    )


def test_malformed_xml(tmp_path, capsys, fmus):
    folder = tmp_path / "bad"
    make_ssp(folder, "<ssd:SystemStructureDescription><oops", {}, archive=False)
    code, text = run_cli(capsys, "run", folder, "-o", tmp_path / "o.mcap")
    assert code == 2
    assert "not well-formed XML" in text and "SystemStructure.ssd" in text


def test_xxe_is_refused(tmp_path, capsys, fmus):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP SECRET")
    ssd = ssd_text("x", [Comp("src", "thermal_source")], [], stop=0.1)
    ssd = ssd.replace(
        '<?xml version="1.0" encoding="UTF-8"?>\n',
        f'<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY xxe SYSTEM "file://{secret}">]>\n',
    )
    ssd = ssd.replace('name="x"', 'name="&xxe;"', 1)
    ssp = make_ssp(tmp_path / "xxe", ssd, {"thermal_source": fmus["thermal_source"]})
    code, text = run_cli(capsys, "run", ssp, "-o", tmp_path / "o.mcap")
    assert code == 2 and "DOCTYPE" in text and "TOP SECRET" not in text


def test_zip_with_path_traversal(tmp_path, capsys):
    ssp = tmp_path / "evil.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", "<x/>")
        zf.writestr("../../evil.txt", "pwned")
    code, text = run_cli(capsys, "run", ssp)
    assert code == 2 and "path traversal" in text
    assert not (tmp_path.parent / "evil.txt").exists()


def test_missing_fmu(tmp_path, capsys, fmus):
    ssp = thermal_ssp(tmp_path, fmus, comps=[Comp("src", "thermal_source"), Comp("dst", "nowhere")])
    code, text = run_cli(capsys, "run", ssp, "-o", tmp_path / "o.mcap")
    assert code == 2 and "dst" in text and "resources/nowhere.fmu" in text
    code, text = run_cli(capsys, "validate", ssp)
    assert code == 1 and "missing-fmu" in text


def test_fmu_without_binary_for_this_platform(tmp_path, capsys, fmus):
    src = fmus["linear"]
    dst = tmp_path / "winonly.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            name = item.filename.replace("binaries/linux64/", "binaries/win64/").replace(".so", ".dll")
            zout.writestr(name, zin.read(item))
    code, text = run_cli(capsys, "run", dst, "-o", tmp_path / "o.mcap")
    assert code == 3 and "no binary for this platform" in text and "win64" in text


def test_fmu_whose_shared_library_dependency_is_missing(tmp_path, capsys):
    from conftest import REPO

    from fmus_src.common.c_fmu import compile_shared, pack

    dep = tmp_path / "libcosimdep.c"
    dep.write_text("double cosim_dep(double x) { return x; }\n")
    compile_shared([dep], tmp_path / "libcosimdep.so")
    user = tmp_path / "user.c"
    user.write_text("double cosim_dep(double);\ndouble use_dep(double x) { return cosim_dep(x); }\n")
    lib = compile_shared(
        [REPO / "fmus_src/linear/linear.c", user],
        tmp_path / "linear.so",
        link=[f"-L{tmp_path}", "-lcosimdep"],
    )
    md = (REPO / "fmus_src/linear/modelDescription.xml").read_bytes()
    fmu = pack(tmp_path / "needsdep.fmu", md, lib, "linear")
    (tmp_path / "libcosimdep.so").unlink()
    code, text = run_cli(capsys, "run", fmu, "-o", tmp_path / "o.mcap")
    assert code == 3, text
    assert "cannot be loaded" in text and "libcosimdep" in text


def test_incompatible_units(tmp_path, capsys, fmus):
    ssp = thermal_ssp(tmp_path, fmus, conns=[connection_xml("src.T", "dst.p_in")])
    code, text = run_cli(capsys, "run", ssp, "-o", tmp_path / "o.mcap")
    assert code == 2 and "degC" in text and "Pa" in text and "do not convert" in text
    code, text = run_cli(capsys, "validate", ssp)
    assert code == 1 and "unit-mismatch" in text


def test_dangling_connection(tmp_path, capsys, fmus):
    ssp = thermal_ssp(tmp_path, fmus, conns=[connection_xml("src.T", "dst.T_nope")])
    code, text = run_cli(capsys, "run", ssp, "-o", tmp_path / "o.mcap")
    assert code == 2 and "T_nope" in text and "dangling" in text
    code, text = run_cli(capsys, "validate", ssp)
    assert code == 1 and "dangling-connection" in text


def test_fmu_returning_error_from_do_step(tmp_path, capsys, fmus):
    out = tmp_path / "o.mcap"
    code, text = run_cli(
        capsys, "run", fmus["linear"], "--param", "fail_at=0.05", "--stop-time", "1", "-o", out
    )
    assert code == 1
    assert "fmi2DoStep returned Error" in text and "injected failure" in text and "t = 0.05" in text
    assert read_mcap(out).channels["linear"].time[-1] == pytest.approx(0.05)


def test_fmu_raising_in_python(tmp_path, capsys, fmus):
    out = tmp_path / "o.mcap"
    code, text = run_cli(
        capsys,
        "run",
        fmus["raiser"],
        "--param",
        "fail_at=0.25",
        "--stop-time",
        "1",
        "--step-size",
        "0.1",
        "-o",
        out,
    )
    assert code == 1 and "RuntimeError" in text and "deliberate failure" in text
    assert len(read_mcap(out).channels["raiser"].time) == 3


def test_nan_on_a_signal_stops_the_run_naming_it(tmp_path, capsys, fmus):
    out = tmp_path / "o.mcap"
    code, text = run_cli(
        capsys,
        "run",
        fmus["raiser"],
        "--param",
        "nan_at=0.35",
        "--stop-time",
        "1",
        "--step-size",
        "0.1",
        "-o",
        out,
    )
    assert code == 1 and "'raiser'" in text and "'y'" in text and "nan" in text and "t = 0.4" in text
    assert len(read_mcap(out).channels["raiser"].time) == 4  # up to the last finite sample


def test_bad_param_usage(tmp_path, capsys, fmus):
    code, text = run_cli(capsys, "run", fmus["linear"], "--param", "k", "-o", tmp_path / "o.mcap")
    assert code == 2 and "NAME=VALUE" in text
    code, text = run_cli(capsys, "run", fmus["linear"], "--param", "y=3", "-o", tmp_path / "o.mcap")
    assert code == 2 and "causality" in text
    code, text = run_cli(capsys, "run", fmus["linear"], "--param", "nope=3", "-o", tmp_path / "o.mcap")
    assert code == 2 and "nope" in text


def test_missing_file(tmp_path, capsys):
    code, text = run_cli(capsys, "run", tmp_path / "nothing.ssp")
    assert code == 2 and "does not exist" in text


_ = shutil
