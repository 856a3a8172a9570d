"""Writing small SSD systems for tests."""

from __future__ import annotations

import shutil
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

HEAD = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"'
    ' xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"'
    ' xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"'
    ' xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping"'
    ' xmlns:cosim="urn:cosim:ssp:1" name="{name}" version="1.0">\n'
)


@dataclass
class Comp:
    name: str
    fmu: str
    connectors: list[tuple[str, str, str, str | None]] = field(default_factory=list)  # name, kind, type, unit
    step: float | None = None
    bindings: str = ""
    #: more attributes of its ``cosim:Component`` annotation, e.g. ``'sandbox="true"'``
    settings: str = ""


def connectors_xml(conns: list[tuple[str, str, str, str | None]]) -> str:
    if not conns:
        return ""
    out = "<ssd:Connectors>"
    for n, kind, typ, unit in conns:
        u = f' unit="{unit}"' if unit else ""
        out += f'<ssd:Connector name="{n}" kind="{kind}"><ssc:{typ}{u}/></ssd:Connector>'
    return out + "</ssd:Connectors>"


def component_xml(c: Comp) -> str:
    ann = ""
    if c.step or c.settings:
        step = f'stepSize="{c.step}" ' if c.step else ""
        ann = (
            '<ssd:Annotations><ssc:Annotation type="org.cosim">'
            f"<cosim:Component {step}{c.settings}/></ssc:Annotation></ssd:Annotations>"
        )
    return (
        f'<ssd:Component name="{c.name}" source="resources/{c.fmu}.fmu">'
        f"{connectors_xml(c.connectors)}{c.bindings}{ann}</ssd:Component>"
    )


def connection_xml(src: str, dst: str, extra: str = "", inner: str = "") -> str:
    se, sc = src.split(".", 1) if "." in src else (None, src)
    ee, ec = dst.split(".", 1) if "." in dst else (None, dst)
    s = f' startElement="{se}"' if se else ""
    e = f' endElement="{ee}"' if ee else ""
    return f'<ssd:Connection{s} startConnector="{sc}"{e} endConnector="{ec}"{extra}>{inner}</ssd:Connection>'


def ssd_text(
    name: str,
    comps: list[Comp],
    connections: list[str],
    *,
    units: str = "",
    stop: float = 1.0,
    master: str = "",
    system_extra: str = "",
    subsystems: str = "",
) -> str:
    ann = ""
    if master:
        ann = (
            '<ssd:Annotations><ssc:Annotation type="org.cosim">'
            f"<cosim:Master {master}/></ssc:Annotation></ssd:Annotations>"
        )
    return (
        HEAD.format(name=name)
        + f'<ssd:System name="{name}">{system_extra}<ssd:Elements>'
        + "".join(component_xml(c) for c in comps)
        + subsystems
        + "</ssd:Elements>"
        + ("<ssd:Connections>" + "".join(connections) + "</ssd:Connections>" if connections else "")
        + "</ssd:System>"
        + (f"<ssd:Units>{units}</ssd:Units>" if units else "")
        + f'<ssd:DefaultExperiment startTime="0" stopTime="{stop}">{ann}</ssd:DefaultExperiment>'
        + "</ssd:SystemStructureDescription>\n"
    )


def make_ssp(
    folder: Path,
    ssd: str,
    fmus: dict[str, Path],
    extra_files: dict[str, str] | None = None,
    archive: bool = True,
) -> Path:
    """Write an SSP folder (and zip it to folder.ssp when ``archive``)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "SystemStructure.ssd").write_text(ssd)
    (folder / "resources").mkdir(exist_ok=True)
    for name, p in fmus.items():
        shutil.copy(p, folder / "resources" / f"{name}.fmu")
    for rel, text in (extra_files or {}).items():
        (folder / rel).parent.mkdir(parents=True, exist_ok=True)
        (folder / rel).write_text(text)
    if not archive:
        return folder
    ssp = folder.with_suffix(".ssp")
    with zipfile.ZipFile(ssp, "w") as zf:
        for f in sorted(folder.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(folder).as_posix())
    return ssp


def free_port() -> int:
    """A UDP port nobody listens on (now)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
