"""Reading an XML model file someone wrote, without trusting it.

:func:`parse_xml_safely` parses a URDF or an MJCF with no DTD, no entity, nothing read from
elsewhere and a bounded size; :func:`check_mjcf_tree` refuses what MuJoCo would read unseen.
The strict decimal numbers of an attribute (``_numbers``: finite, bounded, counted) are read
here too, for the URDF and MJCF readers alike. Errors are one line naming file, element and
value (:class:`bgcrane.errors.ModelFileError`).
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError

__all__ = ["MAX_ABS_NUMBER", "MAX_FILE_BYTES", "check_mjcf_tree", "parse_xml_safely"]

#: Largest model file read [bytes]; a URDF of a serial chain is a few kB.
MAX_FILE_BYTES = 8 * 1024 * 1024
#: Largest magnitude accepted for a number that enters the dynamics (masses [kg], inertias
#: [kg m^2], lengths [m], limits): far beyond any machine in SI units, yet small enough that
#: products such as m |c|^2 over a chain of MAX_LINKS links stay finite in float64.
MAX_ABS_NUMBER = 1e50
#: A decimal number as URDF and MJCF write it (no hex, no underscores, no Unicode digits).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: Characters that separate numbers in an attribute (XML whitespace).
_SEPARATORS = re.compile(r"[ \t\n\r]+")
#: MJCF attributes that hold names or words, never numbers (checked for NaN/Inf otherwise).
_MJCF_TEXT_ATTRIBUTES = frozenset(
    {"name", "class", "childclass", "model", "prefix", "content_type"}
)


def parse_xml_safely(path: str | os.PathLike, *, kind: str = "URDF"):
    """Read and parse an XML model file without trusting it.

    No DTD is loaded, no entity is expanded, nothing outside the file is read, and the size is
    bounded, so an entity bomb, an external entity (XXE) or a huge file gives an error, not a
    hang or a leak. With ``kind='MJCF'`` the tree is also checked for what MuJoCo would read
    or accept unseen (see :func:`check_mjcf_tree`): this must run before MuJoCo sees the file.

    Args:
        path: the file.
        kind: what the file should be, for messages (``'URDF'``, ``'MJCF'``).

    Returns:
        (root element, the bytes read).

    Raises:
        ModelFileError: missing, unreadable, too large, not XML, truncated, or with a DTD; for
            MJCF also the checks of :func:`check_mjcf_tree`.
    """
    from lxml import etree

    path = Path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise ModelFileError(path, f"{kind} file not found; check the path") from None
    except OSError as exc:
        raise ModelFileError(path, f"cannot read {kind} file: {exc.strerror}") from None
    if not path.is_file():
        raise ModelFileError(path, f"{kind} path is not a regular file")
    if size > MAX_FILE_BYTES:
        raise ModelFileError(path, f"{kind} file is larger than {MAX_FILE_BYTES} bytes", value=size)
    try:
        with path.open("rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)  # bounded even if the file grows meanwhile
    except OSError as exc:
        raise ModelFileError(
            path, f"cannot read {kind} file: {exc.strerror or exc}; check its permissions"
        ) from None
    if len(data) > MAX_FILE_BYTES:
        raise ModelFileError(path, f"{kind} file is larger than {MAX_FILE_BYTES} bytes")
    doctype_error = ModelFileError(
        path,
        "a DOCTYPE (DTD or entity declarations) is not allowed in a model file: entities can "
        "expand without bound or read other files; write the values out and delete the DOCTYPE",
        element="<!DOCTYPE>",
    )
    parser = etree.XMLParser(
        resolve_entities=False,
        no_network=True,
        load_dtd=False,
        dtd_validation=False,
        huge_tree=False,
        remove_comments=True,
        remove_pis=True,
    )
    try:
        root = etree.fromstring(data, parser=parser)
    except etree.XMLSyntaxError as exc:
        if b"<!DOCTYPE" in data:  # an entity bomb or XXE trips the parser before our check
            raise doctype_error from None
        raise ModelFileError(
            path,
            f"not well-formed XML ({exc.msg}); the file may be truncated or not {kind}",
            element=f"line {exc.lineno}",
        ) from None
    except (etree.LxmlError, ValueError, LookupError) as exc:
        raise ModelFileError(path, f"not XML: {exc}") from None
    if root is None:
        raise ModelFileError(path, f"not XML: empty {kind} file")
    doc = root.getroottree().docinfo
    if doc.doctype or doc.internalDTD is not None:
        raise doctype_error
    if kind == "MJCF":
        check_mjcf_tree(path, root)
    return root, data


def check_mjcf_tree(path: str | os.PathLike, root) -> None:
    """Refuse what MuJoCo would read from elsewhere or accept without complaint in an MJCF tree.

    MuJoCo's own parser follows ``<include file=...>`` and asset ``file`` attributes to any
    path, and compiles NaN and Inf (with a printed warning at most). So: the root must be
    ``<mujoco>``; ``<include>`` is refused (bgcrane checks one self-contained file); an asset
    file (``file``, ``fileback``, ..., and the compiler's ``meshdir``, ``texturedir``,
    ``assetdir``) must be a relative path that stays inside the model's directory; and no
    attribute holding numbers may hold NaN or Inf (or a number that overflows to Inf).

    Args:
        path: the MJCF file (for messages and for resolving asset files).
        root: its parsed root element (from :func:`parse_xml_safely`).

    Raises:
        ModelFileError: the first violation, naming the element and the value.
    """
    path = Path(path)
    if root.tag != "mujoco":
        raise ModelFileError(
            path, "the root element of an MJCF file must be <mujoco>", element=f"<{root.tag}>"
        )
    names = {v for el in root.iter() if isinstance(el.tag, str) for v in [el.get("name")] if v}
    base = path.resolve().parent
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        where = _mjcf_where(el)
        if el.tag == "include":
            raise ModelFileError(
                path,
                "<include> is not allowed: bgcrane checks one self-contained MJCF file and will "
                "not read other files; paste the included file's content in its place",
                element=where,
                value=el.get("file"),
            )
        for key, text in el.attrib.items():
            if key.startswith("file") or key in ("meshdir", "texturedir", "assetdir"):
                target = Path(text)
                if target.is_absolute() or not (base / target).resolve().is_relative_to(base):
                    raise ModelFileError(
                        path,
                        "a file reference must be a relative path inside the model's directory",
                        element=f"{where} / {key}",
                        value=text,
                    )
                continue
            if key in _MJCF_TEXT_ATTRIBUTES or (el.tag == "text" and key == "data"):
                continue
            if text in names:  # a reference to an object that happens to be named 'inf'
                continue
            tokens = _tokens(text)
            if tokens and any(_is_non_finite_word(t) for t in tokens):
                raise ModelFileError(
                    path,
                    "numbers must be finite (no NaN or Inf); write the actual value",
                    element=f"{where} / {key}",
                    value=text,
                )


def _mjcf_where(el) -> str:
    """``worldbody / body 'boom' / joint 'luff'``: an MJCF element and its named ancestors."""
    parts = []
    while el is not None and el.getparent() is not None:
        name = el.get("name")
        parts.append(f"{el.tag} '{name}'" if name else el.tag)
        el = el.getparent()
    return " / ".join(reversed(parts)) or f"<{el.tag}>"


def _tokens(text: str) -> list[str]:
    stripped = text.strip(" \t\n\r")
    return _SEPARATORS.split(stripped) if stripped else []


def _is_non_finite_word(token: str) -> bool:
    """True for what C's strtod or Python's float reads as NaN or Inf (``nan``, ``-Infinity``,
    ``1e400``)."""
    try:
        return not math.isfinite(float(token))
    except ValueError:
        return False


def _numbers(
    path, element: str, text: str | None, count: int | None, *, default: str, bound: bool = True
) -> np.ndarray:
    """Parse an attribute holding ``count`` decimal numbers (any count if None), strictly.

    Raises:
        ModelFileError: not decimal numbers, the wrong count, NaN/Inf, or (``bound``) a
            magnitude above :data:`MAX_ABS_NUMBER`.
    """
    raw = default if text is None else text
    tokens = _tokens(raw)
    want = "numbers" if count is None else f"{count} number{'s' if count != 1 else ''}"
    if any(_is_non_finite_word(t) for t in tokens):
        raise ModelFileError(
            path,
            "numbers must be finite (no NaN or Inf); write the actual value",
            element=element,
            value=raw,
        )
    if not all(_NUMBER.fullmatch(t) for t in tokens):
        raise ModelFileError(
            path,
            f"expected {want} in decimal notation, separated by spaces",
            element=element,
            value=raw,
        )
    if count is not None and len(tokens) != count:
        raise ModelFileError(
            path, f"expected {want}, found {len(tokens)}", element=element, value=raw
        )
    values = np.array([float(t) for t in tokens])
    if bound and np.any(np.abs(values) > MAX_ABS_NUMBER):
        raise ModelFileError(
            path,
            f"a magnitude above {MAX_ABS_NUMBER:g} is outside any physical range in SI units "
            "and would overflow the dynamics; check the units",
            element=element,
            value=raw,
        )
    return values
