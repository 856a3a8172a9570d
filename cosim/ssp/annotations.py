"""cosim's SSD annotations for master settings, and OSP's, which are honoured too.

cosim's namespace is ``urn:cosim:ssp:1`` under annotation type ``org.cosim``::

    <ssd:DefaultExperiment startTime="0" stopTime="600">
      <ssd:Annotations>
        <ssc:Annotation type="org.cosim">
          <cosim:Master xmlns:cosim="urn:cosim:ssp:1"
                        baseStepSize="0.01" algorithm="gauss-seidel" stopWhen="mission.done"
                        summary="components.report:summarize" plot="components.report:plot"/>
        </ssc:Annotation>
      </ssd:Annotations>
    </ssd:DefaultExperiment>

    <ssd:Component name="imu" source="resources/imu.fmu">
      <ssd:Annotations>
        <ssc:Annotation type="org.cosim">
          <cosim:Component xmlns:cosim="urn:cosim:ssp:1" stepSize="0.1"/>
        </ssc:Annotation>
      </ssd:Annotations>
    </ssd:Component>

``stopWhen`` names a Boolean output that ends the run when true; ``summary`` names a
Python function ``f(recording: Path, summary: dict) -> str`` that ``cosim run`` calls after
the recording is closed: it adds the scenario's own keys to the summary dict (written as
``RUN.summary.json``) and returns a short text to print; ``plot`` names a function
``f(recording: Path, out_dir: Path) -> list[Path]`` that ``cosim plot`` calls (the hook is
kept in the recording's metadata, so the plot needs only the MCAP).

OSP's ``com.opensimulationplatform`` annotations are read as well: ``osp:StepSizeHint
value=".."`` on a component, and ``osp:FixedStepAlgorithm baseStepSize=".."`` (inside
``osp:Algorithm``) on the default experiment. cosim's own take precedence.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from lxml import etree

from ..errors import SspError
from .model import Annotation, MasterSettings
from .xml import NS, local

__all__ = [
    "COSIM_NS",
    "COSIM_TYPE",
    "FRAMES",
    "Contract",
    "read_annotations",
    "master_settings",
    "component_step",
    "connector_contract",
]

#: the frames a connector's contract may name
FRAMES = {"NED", "body", "arm", "thruster", "none"}


@dataclass(frozen=True)
class Contract:
    """A connector's contract beyond type and unit: its rate (Hz), frame and range (connector unit)."""

    rate: float | None = None
    frame: str | None = None
    min: float | None = None
    max: float | None = None


COSIM_NS = "urn:cosim:ssp:1"
COSIM_TYPE = "org.cosim"
OSP_TYPE = "com.opensimulationplatform"
_ALGORITHMS = {"gauss-seidel", "jacobi"}


def read_annotations(el: etree._Element | None) -> tuple[Annotation, ...]:
    """Read the ``ssc:Annotation`` children of an ``Annotations`` element."""
    if el is None:
        return ()
    out = []
    for a in el.iterfind("ssc:Annotation", NS):
        inner = "".join(etree.tostring(c, encoding="unicode") for c in a if isinstance(c.tag, str))
        out.append(Annotation(a.get("type", ""), inner))
    return tuple(out)


def _elements(annotations: tuple[Annotation, ...], types: set[str]) -> list[etree._Element]:
    out = []
    for a in annotations:
        if a.type in types and a.xml:
            wrapper = etree.fromstring(
                f"<w>{a.xml}</w>".encode(), etree.XMLParser(resolve_entities=False, no_network=True)
            )
            out.extend(wrapper.iter())
    return out


def _num(v: str, where: str, attr: str) -> float:
    try:
        x = float(v)
    except ValueError as e:
        raise SspError(f"{where}: annotation attribute {attr}='{v}' is not a number.") from e
    if not x > 0:
        raise SspError(f"{where}: annotation attribute {attr}='{v}' must be positive.")
    return x


def master_settings(annotations: tuple[Annotation, ...], where: str) -> MasterSettings:
    """Return the master settings found in cosim's or OSP's annotations."""
    base = algo = stop = summary = plot = None
    for e in _elements(annotations, {OSP_TYPE}):
        if local(e.tag) == "FixedStepAlgorithm" and e.get("baseStepSize"):
            base = _num(e.get("baseStepSize", ""), where, "baseStepSize")
    for e in _elements(annotations, {COSIM_TYPE}):
        if local(e.tag) != "Master":
            continue
        if e.get("baseStepSize"):
            base = _num(e.get("baseStepSize", ""), where, "baseStepSize")
        if e.get("algorithm"):
            algo = e.get("algorithm")
            if algo not in _ALGORITHMS:
                raise SspError(
                    f"{where}: unknown algorithm '{algo}' in the cosim:Master annotation; "
                    f"use one of {sorted(_ALGORITHMS)}."
                )
        stop = e.get("stopWhen") or stop
        summary = e.get("summary") or summary
        plot = e.get("plot") or plot
        for attr, hook in (("summary", summary), ("plot", plot)):
            if hook is not None and not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", hook):
                raise SspError(
                    f"{where}: the cosim:Master {attr}='{hook}' must name a Python function as "
                    "'package.module:function'."
                )
    return MasterSettings(base, algo, stop, summary, plot)


def connector_contract(annotations: tuple[Annotation, ...], where: str) -> Contract | None:
    """Return the ``cosim:Contract`` of a connector, if it has one.

    ``<cosim:Contract rate="10" frame="NED" min="0" max="12000"/>``: the signal is
    exchanged at ``rate`` Hz, is expressed in ``frame`` (one of :data:`FRAMES`), and stays
    within [min, max] in the connector's unit.
    """
    for e in _elements(annotations, {COSIM_TYPE}):
        if local(e.tag) != "Contract":
            continue
        rate = _num(e.get("rate", ""), where, "rate") if e.get("rate") else None
        frame = e.get("frame")
        if frame is not None and frame not in FRAMES:
            raise SspError(f"{where}: cosim:Contract frame='{frame}' is not one of {sorted(FRAMES)}.")
        lo = _real(e.get("min"), where, "min")
        hi = _real(e.get("max"), where, "max")
        if lo is not None and hi is not None and lo > hi:
            raise SspError(f"{where}: cosim:Contract min={lo:g} is above max={hi:g}.")
        return Contract(rate, frame, lo, hi)
    return None


def _real(v: str | None, where: str, attr: str) -> float | None:
    if v is None:
        return None
    try:
        return float(v)
    except ValueError as e:
        raise SspError(f"{where}: annotation attribute {attr}='{v}' is not a number.") from e


def component_step(annotations: tuple[Annotation, ...], where: str) -> float | None:
    """Return a component's communication step from its annotations, if any."""
    step = None
    for e in _elements(annotations, {OSP_TYPE}):
        if local(e.tag) == "StepSizeHint" and e.get("value"):
            step = _num(e.get("value", ""), where, "StepSizeHint")
    for e in _elements(annotations, {COSIM_TYPE}):
        if local(e.tag) == "Component" and e.get("stepSize"):
            step = _num(e.get("stepSize", ""), where, "stepSize")
    return step
