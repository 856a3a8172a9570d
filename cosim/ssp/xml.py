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


def parse_xml(
    data: bytes,
    source: str | Path,
    error: type[InputError] = InputError,
    warnings: list[str] | None = None,
) -> etree._Element:
    """Parse ``data`` (the bytes of file ``source``) and return the root element.

    A document whose only fault is an undeclared namespace prefix (tools write
    ``<osp:Foo>`` inside annotations without declaring ``osp``) is read anyway, the
    undeclared elements keeping their prefixed names, and each fault is appended to
    ``warnings``; any other fault is an error.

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
        recovered = _namespace_faults_only(data)
        if recovered is not None:
            root, faults = recovered
            if warnings is not None:
                warnings.extend(f"'{source}': {f}; read anyway" for f in faults)
            return root
        raise error(
            f"'{source}' is not well-formed XML: {e.msg} (line {e.lineno}). Fix the file, "
            "or regenerate it with the tool that wrote it."
        ) from e


def _namespace_faults_only(data: bytes) -> tuple[etree._Element, list[str]] | None:
    """Re-parse leniently; return the tree if every fault was an undeclared namespace prefix."""
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        huge_tree=False,
        remove_comments=True,
        recover=True,
    )
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError:
        return None
    log = parser.error_log
    if root is None or not log or any(e.domain_name != "NAMESPACE" for e in log):
        return None
    return root, [f"line {e.line}: {e.message}" for e in log]


def local(tag: object) -> str:
    """Return the local name of an element tag (``{ns}Name`` -> ``Name``)."""
    t = str(tag).rsplit("}", 1)[-1]
    return t.rsplit(":", 1)[-1]  # an element whose prefix was never declared keeps it
