"""XXE-safe XML parsing for SSP and FMI documents.

Documents with a DOCTYPE are refused outright (SSP and FMI files never need one), so
neither external entities (XXE) nor entity expansion (billion laughs) can happen; the
parser itself is configured never to resolve entities or touch the network.
"""

from __future__ import annotations

import re
from pathlib import Path

from lxml import etree

from ..errors import InputError

__all__ = ["parse_xml", "NS"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "ssm": "http://ssp-standard.org/SSP1/SystemStructureParameterMapping",
    "ssb": "http://ssp-standard.org/SSP1/SystemStructureSignalDictionary",
}

_DOCTYPE = re.compile(rb"<!\s*(DOCTYPE|ENTITY)", re.IGNORECASE)


def _parser() -> etree.XMLParser:
    return etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
    )


def parse_xml(data: bytes, source: str | Path, error: type[InputError] = InputError) -> etree._Element:
    """Parse ``data`` (the bytes of file ``source``) and return the root element.

    Raises
    ------
    InputError
        (or the subclass given as ``error``) naming the file and the line of the fault.
    """
    if _DOCTYPE.search(data[:65536]) or _DOCTYPE.search(data):
        raise error(
            f"'{source}' contains a DOCTYPE or ENTITY declaration. cosim refuses those "
            "(they enable XML external-entity attacks and are never needed in SSP or FMI "
            "files): remove the declaration."
        )
    try:
        return etree.fromstring(data, _parser())
    except etree.XMLSyntaxError as e:
        raise error(
            f"'{source}' is not well-formed XML: {e.msg} (line {e.lineno}). Fix the file, "
            "or regenerate it with the tool that wrote it."
        ) from e


def local(tag: object) -> str:
    """Return the local name of an element tag (``{ns}Name`` -> ``Name``)."""
    t = str(tag)
    return t.rsplit("}", 1)[-1]
