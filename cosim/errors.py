"""The error hierarchy of cosim, rooted in :class:`CosimError`.

Every error carries the exit code the command line uses for it, and a message written
as one readable paragraph: what went wrong, where (file, component, variable) and what
to do about it.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "CosimError",
    "UsageError",
    "InputError",
    "ArchiveError",
    "SspError",
    "ModelDescriptionError",
    "FmuLoadError",
    "SimulationError",
    "FmiError",
    "SignalError",
    "ValidationError",
    "FmuCrashed",
    "FmuTimeout",
]


class CosimError(Exception):
    """Base of every error cosim raises on purpose."""

    exit_code: int = 1


class UsageError(CosimError):
    """The command line or API call was malformed (exit code 2)."""

    exit_code = 2


class InputError(CosimError):
    """An input file could not be read or makes no sense (exit code 2)."""

    exit_code = 2


class ArchiveError(InputError):
    """An .ssp or .fmu archive is unsafe or unreadable."""


class SspError(InputError):
    """An SSD, SSV or SSM file is malformed or inconsistent."""


class ModelDescriptionError(InputError):
    """An FMU's modelDescription.xml is malformed."""


class FmuLoadError(CosimError):
    """An FMU cannot be loaded on this machine (exit code 3).

    A missing platform binary, or a shared library that fails to load.
    """

    exit_code = 3


class SimulationError(CosimError):
    """The simulation itself failed (exit code 1)."""

    exit_code = 1


class FmiError(SimulationError):
    """An FMI function returned a status worse than the caller accepts.

    Parameters
    ----------
    instance
        The FMU instance (component) name.
    function
        The FMI function that failed, e.g. ``fmi2DoStep``.
    status
        The status name: ``Discard``, ``Error``, ``Fatal``, ``Pending``.
    messages
        The FMU's last log messages, oldest first.
    time
        Simulation time of the failure in seconds, if known.
    """

    def __init__(
        self,
        instance: str,
        function: str,
        status: str,
        messages: Sequence[str] = (),
        time: float | None = None,
    ) -> None:
        self.instance = instance
        self.function = function
        self.status = status
        self.messages = list(messages)
        self.time = time
        at = f" at t = {time:g} s" if time is not None else ""
        text = f"Component '{instance}': {function} returned {status}{at}."
        if self.messages:
            text += " The FMU said: " + " | ".join(m.strip() for m in self.messages[-5:])
        else:
            text += " The FMU logged nothing; run with --debug to enable FMU debug logging."
        super().__init__(text)


class SignalError(SimulationError):
    """A signal took a value that is not allowed (NaN, Inf, out of range)."""

    def __init__(self, component: str, variable: str, value: float, time: float) -> None:
        self.component = component
        self.variable = variable
        self.value = value
        self.time = time
        super().__init__(
            f"Component '{component}', variable '{variable}' became {value!r} at "
            f"t = {time:g} s. The run was stopped there; the recording up to this time is "
            "kept. Check the inputs and parameters of that component."
        )


class RangeError(SignalError):
    """A signal left its declared range, and the range policy says stop."""

    def __init__(
        self, component: str, variable: str, value: float, time: float, lo: float, hi: float
    ) -> None:
        SimulationError.__init__(
            self,
            f"Component '{component}', variable '{variable}' = {value!r} at t = {time:g} s is outside "
            f"its declared range [{lo:g}, {hi:g}] (range policy: stop). The run was stopped there; the "
            "recording up to this time is kept. Check that component's inputs, or run with "
            "--range-policy warn to go on.",
        )
        self.component, self.variable, self.value, self.time = component, variable, value, time


class ValidationError(CosimError):
    """Static validation found problems (exit code 1)."""

    exit_code = 1


class FmuCrashed(SimulationError):
    """An FMU hosted in a worker process (or the run's own process) died.

    Parameters
    ----------
    instance
        The component.
    function
        The FMI call that was running, e.g. ``fmi2DoStep``.
    how
        How it died: ``killed by signal 11 (SIGSEGV)``, ``exited with code 0``.
    time
        The simulated time of the failing call.
    output
        The last lines the process wrote to its standard error.
    """

    def __init__(
        self, instance: str, function: str, how: str, time: float | None, output: Sequence[str] = ()
    ) -> None:
        self.instance, self.function, self.how, self.time = instance, function, how, time
        self.output = list(output)
        at = f" at t = {time:g} s" if time is not None else ""
        text = (
            f"Component '{instance}': its FMU died during {function}{at}: the process {how}. "
            "The run was stopped there; every other FMU was terminated, and the recording up to the "
            "last finished step is kept."
        )
        lines = [x.strip() for x in self.output if x.strip() and not x.strip().startswith("File ")]
        if lines:
            text += " Its last output: " + " | ".join(lines[-4:])
        text += " The FMU is faulty: report it to its supplier with this message and the recording."
        super().__init__(text)


class FmuTimeout(SimulationError):
    """An FMU call did not return within the step timeout (``--step-timeout``)."""

    def __init__(self, instance: str, function: str, timeout: float, time: float | None) -> None:
        self.instance, self.function, self.timeout, self.time = instance, function, timeout, time
        at = f" at t = {time:g} s" if time is not None else ""
        super().__init__(
            f"Component '{instance}': {function}{at} did not return within the step timeout of {timeout:g} s "
            "(--step-timeout); its process was killed. The run was stopped there; every other FMU was "
            "terminated, and the recording up to the last finished step is kept. Raise the timeout if the "
            "FMU is only slow."
        )
