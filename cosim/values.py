"""Values of variables: text from the command line turned into a port's type, and run seeds."""

from __future__ import annotations

import dataclasses
import zlib
from typing import Any

from .errors import UsageError
from .signals import n_elements
from .system import Port

__all__ = ["parse_value", "component_seed"]


def parse_value(port: Port, text: Any) -> Any:
    """Convert ``text`` (a string from the command line, or a value) to ``port``'s type.

    An FMI 3.0 array takes a sequence, or a string of values separated by spaces or
    commas (row-major), of exactly its size.
    """
    st = port.variable.signal_type
    if port.variable.shape:
        items = list(text) if isinstance(text, list | tuple) else str(text).replace(",", " ").split()
        n = n_elements(port.variable)
        if len(items) != n:
            raise UsageError(
                f"Value '{text}' for {port.name}: the array has {n} element(s) (shape "
                f"{'x'.join(map(str, port.variable.shape))}), {len(items)} given."
            )
        scalar = Port(port.component, dataclasses.replace(port.variable, shape=()))
        return tuple(parse_value(scalar, x) for x in items)
    try:
        if st == "Real":
            return float(text)
        if st == "Integer":
            if isinstance(text, str) and not text.lstrip("-").isdigit():
                raise ValueError(text)
            return int(text)
        if st == "Boolean":
            if isinstance(text, bool):
                return text
            t = str(text).lower()
            if t not in ("true", "false", "1", "0"):
                raise ValueError(text)
            return t in ("true", "1")
        return str(text)
    except (TypeError, ValueError):
        raise UsageError(f"Value '{text}' for {port.name} is not a valid {port.variable.type}.") from None


def component_seed(seed: int, component: str) -> int:
    """Derive a component's seed from the run seed: stable, distinct per component."""
    return (zlib.crc32(component.encode()) ^ (seed * 2654435761)) % 2_147_483_647
