"""cosim's SSD annotations for master settings, and OSP's, which are honoured too.

cosim's namespace is ``urn:cosim:ssp:1`` under annotation type ``org.cosim``::

    <ssd:DefaultExperiment startTime="0" stopTime="600">
      <ssd:Annotations>
        <ssc:Annotation type="org.cosim">
          <cosim:Master xmlns:cosim="urn:cosim:ssp:1"
                        baseStepSize="0.01" algorithm="gauss-seidel" stopWhen="mission.done"
                        summary="scenarios.observers.summary:summarize"
                        plot="scenarios.observers.figures:plot"/>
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

A component may also say ``tolerance=".."`` (the relative tolerance a model-exchange FMU
is integrated with), ``isolate="true"`` (host the FMU in a worker process of its own,
as ``cosim run --isolate`` does) and ``sandbox="true"`` (the FMU is untrusted: confine its
worker with the kernel, as ``cosim run --sandbox`` does; :mod:`cosim.sandbox`).

Other tools' annotations are read as hints, cosim's own taking precedence:

- OSP (``com.opensimulationplatform``, libcosim): ``osp:StepSizeHint value=".."`` on a
  component, ``osp:FixedStepAlgorithm baseStepSize=".."`` (inside ``osp:Algorithm``) on
  the default experiment; and the older ``org.open-simulation-platform``
  ``osp:FixedStepMaster stepSize=".."``;
- OpenModelica (``org.openmodelica``, OMSimulator): ``oms:FixedStepMaster stepSize``
  and ``oms:SimulationInformation fixedStepSize`` for the base step, their
  ``relativeTolerance`` (and ``oms:VariableStepSolver relativeTolerance``) for model
  exchange;
- Vico (``com.github.ntnu-ihb.vico``): ``vico:FixedStepAlgorithm baseStepSize``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from lxml import etree

from ..coupling import Coupling
from ..errors import SspError
from .model import Annotation, MasterSettings
from .xml import NS, local

__all__ = [
    "COSIM_NS",
    "COSIM_TYPE",
    "FRAMES",
    "Contract",
    "ComponentSettings",
    "read_annotations",
    "master_settings",
    "component_settings",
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


@dataclass(frozen=True)
class ComponentSettings:
    """What a component's annotations say about how to run it."""

    step_size: float | None = None
    tolerance: float | None = None
    isolate: bool = False
    sandbox: bool = False


COSIM_NS = "urn:cosim:ssp:1"
COSIM_TYPE = "org.cosim"
OSP_TYPE = "com.opensimulationplatform"
OSP_OLD_TYPE = "org.open-simulation-platform"
OMS_TYPE = "org.openmodelica"
VICO_TYPE = "com.github.ntnu-ihb.vico"
_ALGORITHMS = {"gauss-seidel", "jacobi", "adaptive"}


def read_annotations(el: etree._Element | None, warnings: list[str] | None = None) -> tuple[Annotation, ...]:
    """Read the ``ssc:Annotation`` children of an ``Annotations`` element.

    Each keeps its content as XML text, with the namespace declarations it uses (also
    those declared on the document's root), so it can be parsed on its own later.
    """
    if el is None:
        return ()
    out = []
    for a in el.iterfind("ssc:Annotation", NS):
        inner = "".join(etree.tostring(c, encoding="unicode") for c in a if isinstance(c.tag, str))
        out.append(Annotation(a.get("type", ""), inner))
    return tuple(out)


def _elements(annotations: tuple[Annotation, ...], types: set[str]) -> list[etree._Element]:
    from .xml import parse_xml

    out = []
    for a in annotations:
        if a.type in types and a.xml:
            wrapper = parse_xml(f"<w>{a.xml}</w>".encode(), f"annotation '{a.type}'", warnings=[])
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


def _hint(v: str | None) -> float | None:
    """Return a peer tool's numeric hint: a positive number, or None (ignored) when it is not one."""
    if v is None:
        return None
    try:
        x = float(v)
    except ValueError:
        return None
    return x if x > 0 and x == x and x != float("inf") else None


def master_settings(annotations: tuple[Annotation, ...], where: str) -> MasterSettings:
    """Return the master settings found in cosim's annotations or those of other tools."""
    base = algo = stop = summary = plot = scene = tol = None
    coupling: Coupling | None = None
    for e in _elements(annotations, {OSP_TYPE, OSP_OLD_TYPE, VICO_TYPE}):
        tag = local(e.tag)
        if tag == "FixedStepAlgorithm" and e.get("baseStepSize"):
            base = _hint(e.get("baseStepSize")) or base
        elif tag == "FixedStepMaster" and e.get("stepSize"):
            base = _hint(e.get("stepSize")) or base
    for e in _elements(annotations, {OMS_TYPE}):
        tag = local(e.tag)
        if tag == "FixedStepMaster":
            base = base or _hint(e.get("stepSize"))
            tol = tol or _hint(e.get("relativeTolerance"))
        elif tag == "SimulationInformation":
            base = base or _hint(e.get("fixedStepSize"))
            tol = tol or _hint(e.get("relativeTolerance"))
        elif tag == "VariableStepSolver":
            tol = tol or _hint(e.get("relativeTolerance"))
    for e in _elements(annotations, {COSIM_TYPE}):
        if local(e.tag) != "Master":
            continue
        if e.get("baseStepSize"):
            base = _num(e.get("baseStepSize", ""), where, "baseStepSize")
        if e.get("tolerance"):
            tol = _num(e.get("tolerance", ""), where, "tolerance")
        if e.get("algorithm"):
            algo = e.get("algorithm")
            if algo not in _ALGORITHMS:
                raise SspError(
                    f"{where}: unknown algorithm '{algo}' in the cosim:Master annotation; "
                    f"use one of {sorted(_ALGORITHMS)}."
                )
        stop = e.get("stopWhen") or stop
        coupling = _coupling(e, where) or coupling
        summary = e.get("summary") or summary
        plot = e.get("plot") or plot
        scene = e.get("scene") or scene
        for attr, hook in (("summary", summary), ("plot", plot), ("scene", scene)):
            if hook is not None and not re.fullmatch(r"[A-Za-z_][\w.]*:[A-Za-z_]\w*", hook):
                raise SspError(
                    f"{where}: the cosim:Master {attr}='{hook}' must name a Python function as "
                    "'package.module:function'."
                )
    return MasterSettings(base, tol, algo, stop, summary, plot, scene, coupling)


def _coupling(e: etree._Element, where: str) -> Coupling | None:
    """Read the coupling attributes of a ``cosim:Master`` annotation (None: it has none)."""
    c = Coupling()
    found = False
    for attr, name, kind in (
        ("algebraicLoops", "algebraic_loops", ("solve", "delay")),
        ("loopSolver", "loop_solver", ("anderson", "newton")),
    ):
        v = e.get(attr)
        if v is not None:
            if v not in kind:
                raise SspError(f"{where}: cosim:Master {attr}='{v}': use one of {', '.join(kind)}.")
            setattr(c, name, v)
            found = True
    for attr, name in (("loopTolerance", "loop_tolerance"), ("stepTolerance", "step_rtol"),
                       ("stepAbsoluteTolerance", "step_atol"), ("minStep", "min_step"),
                       ("maxStep", "max_step")):  # fmt: skip
        if e.get(attr) is not None:
            setattr(c, name, _num(e.get(attr, ""), where, attr))
            found = True
    for attr, name in (("loopIterations", "loop_iterations"), ("extrapolation", "extrapolation")):
        v = e.get(attr)
        if v is not None:
            ok = v.isdigit() and (int(v) <= 2 if name == "extrapolation" else int(v) >= 1)
            if not ok:
                what = "0, 1 or 2" if name == "extrapolation" else "a whole number of at least 1"
                raise SspError(f"{where}: cosim:Master {attr}='{v}' must be {what}.")
            setattr(c, name, int(v))
            found = True
    return c if found else None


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


def component_settings(annotations: tuple[Annotation, ...], where: str) -> ComponentSettings:
    """Return a component's step, tolerance and isolation from its annotations."""
    step = tol = None
    flags = {"isolate": False, "sandbox": False}
    for e in _elements(annotations, {OSP_TYPE}):
        if local(e.tag) == "StepSizeHint" and e.get("value"):
            step = _hint(e.get("value")) or step
    for e in _elements(annotations, {OMS_TYPE}):
        if local(e.tag) in ("SimulationInformation", "VariableStepSolver", "FixedStepSolver"):
            tol = tol or _hint(e.get("relativeTolerance"))
    for e in _elements(annotations, {COSIM_TYPE}):
        if local(e.tag) != "Component":
            continue
        if e.get("stepSize"):
            step = _num(e.get("stepSize", ""), where, "stepSize")
        if e.get("tolerance"):
            tol = _num(e.get("tolerance", ""), where, "tolerance")
        for flag in flags:
            v = e.get(flag)
            if v is None:
                continue
            if v not in ("true", "false", "1", "0"):
                raise SspError(f"{where}: cosim:Component {flag}='{v}' must be true or false.")
            flags[flag] = v in ("true", "1")
    return ComponentSettings(step, tol, flags["isolate"], flags["sandbox"])


def component_step(annotations: tuple[Annotation, ...], where: str) -> float | None:
    """Return a component's communication step from its annotations, if any."""
    return component_settings(annotations, where).step_size
