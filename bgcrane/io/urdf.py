"""Read a URDF serial chain (through yourdfpy) into a typed, validated kinematic description."""

from __future__ import annotations

import io
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bgcrane.errors import ModelFileError, ModelStructureError

__all__ = [
    "Body",
    "Chain",
    "Frame",
    "Joint",
    "check_mjcf_tree",
    "load_chain",
    "parse_xml_safely",
]

#: Largest model file read [bytes]; a URDF of a serial chain is a few kB.
MAX_FILE_BYTES = 8 * 1024 * 1024
#: Joint types that move and are supported.
MOVING_TYPES = ("revolute", "continuous", "prismatic")
#: Joint types that URDF defines but a fixed-base tree of 1-DOF joints cannot hold.
UNSUPPORTED_TYPES = ("floating", "planar")
#: Most moving joints accepted: arms have up to ~10, humanoids and hands 30-60; dM/dq grows as
#: n^3 per state (64^3 doubles = 2 MB), so Model takes large batches in chunks
#: (bgcrane.rigid.model.DM_DOUBLES) and a file cannot ask for more.
MAX_DOF = 64
#: Most links accepted: bounds the loader's time and memory whatever the file holds.
MAX_LINKS = 4096
#: Largest magnitude accepted for a number that enters the dynamics (masses [kg], inertias
#: [kg m^2], lengths [m], limits): far beyond any machine in SI units, yet small enough that
#: products such as m |c|^2 over a chain of MAX_LINKS links stay finite in float64.
MAX_ABS_NUMBER = 1e50
#: A decimal number as URDF and MJCF write it (no hex, no underscores, no Unicode digits).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
#: Characters that separate numbers in an attribute (XML whitespace).
_SEPARATORS = re.compile(r"[ \t\n\r]+")
#: Numeric attributes of the URDF elements below <link>, <joint> and <material>, with the count
#: of numbers each holds (None: any count); every one must be finite even if bgcrane ignores it.
URDF_NUMERIC_ATTRIBUTES = {
    "xyz": 3,
    "rpy": 3,
    "value": 1,
    "ixx": 1,
    "ixy": 1,
    "ixz": 1,
    "iyy": 1,
    "iyz": 1,
    "izz": 1,
    "size": 3,
    "radius": 1,
    "length": 1,
    "scale": None,  # mesh scale: one or three numbers in the wild
    "rgba": 4,
    "rising": 1,
    "falling": 1,
    "damping": 1,
    "friction": 1,
    "lower": 1,
    "upper": 1,
    "effort": 1,
    "velocity": 1,
    "multiplier": 1,
    "offset": 1,
    "soft_lower_limit": 1,
    "soft_upper_limit": 1,
    "k_position": 1,
    "k_velocity": 1,
}
#: MJCF attributes that hold names or words, never numbers (checked for NaN/Inf otherwise).
_MJCF_TEXT_ATTRIBUTES = frozenset(
    {"name", "class", "childclass", "model", "prefix", "content_type"}
)


@dataclass(frozen=True)
class Joint:
    """A moving joint of the chain.

    Attributes:
        name: joint name in the URDF.
        type: ``'revolute'``, ``'continuous'`` or ``'prismatic'``.
        origin: pose of the joint frame in the frame of the moving parent body (the body of the
            previous moving joint, or the fixed base), shape (4, 4); the child body frame
            coincides with the joint frame at q = 0.
        axis: unit joint axis in the joint frame, shape (3,).
        lower, upper: position limits [rad or m], or None (continuous, or not given).
        effort: effort limit [N m or N], or None.
        velocity: velocity limit [rad/s or m/s], or None.
        mimic: ``(joint, multiplier, offset)`` of a URDF ``<mimic>``, or None. The joint is
            still an independent degree of freedom (as Pinocchio's URDF parser makes it);
            the coupling is recorded, not applied.
        damping: ``<dynamics damping>`` [N m s/rad or N s/m], recorded (the dynamics here
            have none; the MJCF comparison lists it).
    """

    name: str
    type: str
    origin: np.ndarray
    axis: np.ndarray
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    mimic: tuple[str, float, float] | None = None
    damping: float = 0.0

    @property
    def is_revolute(self) -> bool:
        """True for revolute and continuous joints."""
        return self.type != "prismatic"


@dataclass(frozen=True)
class Body:
    """The rigid body moved by one joint, with every fixed descendant link merged into it.

    Attributes:
        name: the URDF link that is the joint's child.
        mass_kg: total mass [kg] (zero for a massless frame).
        com_m: centre of mass in the body frame [m], shape (3,).
        inertia_com: rotational inertia about the COM in body axes [kg m^2], shape (3, 3).
        links: names of the URDF links merged into this body (its own first).
    """

    name: str
    mass_kg: float
    com_m: np.ndarray
    inertia_com: np.ndarray
    links: tuple[str, ...]


@dataclass(frozen=True)
class Frame:
    """A URDF link frame, fixed to a body.

    Attributes:
        name: link name.
        body: index of the body it is fixed to, or -1 for the fixed base.
        placement: pose of the frame in that body's frame (or in the world), shape (4, 4).
    """

    name: str
    body: int
    placement: np.ndarray


@dataclass(frozen=True)
class Chain:
    """A fixed-base kinematic tree read from a URDF (a serial chain is the common case).

    Attributes:
        name: the robot name.
        path: the URDF file.
        joints: the moving joints in depth-first order (Pinocchio's), length n: a joint's
            parent body comes before it.
        bodies: ``bodies[i]`` is moved by ``joints[i]``, length n.
        frames: every URDF link by name (including the base and merged fixed links).
        base_link: the root link (its mass, if any, is welded to the world).
        parents: ``parents[i]`` is the body that joint i moves relative to (−1: the fixed
            base), length n; default (empty): a serial chain, ``parents[i] = i − 1``.
        base_body: the root link with every link welded to it merged in, in the root link's
            frame (ignored on a fixed base; the free-flyer body of
            :class:`bgcrane.rigid.floating.FloatingModel`), or None.
    """

    name: str
    path: str
    joints: tuple[Joint, ...]
    bodies: tuple[Body, ...]
    frames: dict[str, Frame] = field(default_factory=dict)
    base_link: str = ""
    parents: tuple[int, ...] = ()
    base_body: Body | None = None

    def __post_init__(self):
        if not self.parents:
            object.__setattr__(self, "parents", tuple(range(-1, len(self.joints) - 1)))
        if len(self.parents) != len(self.joints) or any(
            not -1 <= p < i for i, p in enumerate(self.parents)
        ):
            raise ValueError(f"parents {self.parents}: each must precede its joint")

    @property
    def is_serial(self) -> bool:
        """True when every joint moves relative to the previous one (no branch)."""
        return self.parents == tuple(range(-1, len(self.joints) - 1))

    @property
    def dof(self) -> int:
        """Number of degrees of freedom n."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names from base to tip."""
        return tuple(j.name for j in self.joints)

    @property
    def leaf_frame(self) -> str:
        """The last URDF link fixed to the last body (the chain's tip frame)."""
        last = len(self.bodies) - 1
        names = [f.name for f in self.frames.values() if f.body == last]
        return names[-1]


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


def _element_path(el, top) -> str:
    """``link 'a' / visual / geometry / box`` for an element below a named ``top`` element."""
    parts = []
    while el is not None and el is not top:
        parts.append(el.tag)
        el = el.getparent()
    name = top.get("name")
    head = f"{top.tag} '{name}'" if name else top.tag
    return " / ".join([head, *reversed(parts)])


def _check_every_number(path, root) -> None:
    """Every numeric attribute below <link>, <joint> and <material> is finite and well written,
    including those bgcrane does not use (visual geometry, dynamics, mimic, colours): a file
    holding NaN anywhere is not trusted. Extension elements (<gazebo>, <transmission>) are
    left alone."""
    for top in root:
        if top.tag not in ("link", "joint", "material"):
            continue
        for el in top.iter():
            if not isinstance(el.tag, str):
                continue
            for key, text in el.attrib.items():
                if key in URDF_NUMERIC_ATTRIBUTES:
                    where = f"{_element_path(el, top)} / {key}"
                    count = URDF_NUMERIC_ATTRIBUTES[key]
                    _numbers(path, where, text, count, default="", bound=False)


def _find_cycle(path, parent_joint: dict, start: str) -> ModelStructureError:
    """The error for the kinematic loop met by walking up parent joints from ``start``."""
    seen: list[str] = []
    link = start
    while link in parent_joint and link not in seen:
        seen.append(link)
        link = parent_joint[link].parent
    if link in seen:
        cycle = seen[seen.index(link) :]
        joints = [parent_joint[x].name for x in cycle]
        return ModelStructureError(
            path,
            "a kinematic loop through links "
            + " -> ".join(f"'{x}'" for x in [*reversed(cycle), cycle[-1]])
            + f" (joints {joints}); a URDF must be a tree: remove one of these joints",
            element=f"joint '{joints[0]}'",
        )
    return ModelStructureError(
        path, "some links are not connected to the root", element=f"link '{start}'"
    )


def _check_raw_tree(path, root) -> None:
    """Checks that yourdfpy does not make (it fills missing values with defaults)."""
    if root.tag != "robot":
        raise ModelFileError(
            path, "the root element of a URDF must be <robot>", element=f"<{root.tag}>"
        )
    if not root.get("name"):
        raise ModelFileError(path, "the <robot> element needs a name attribute", element="<robot>")
    links = root.findall("link")
    if len(links) > MAX_LINKS:
        raise ModelStructureError(
            path,
            f"more than {MAX_LINKS} links; not a serial chain bgcrane can check",
            value=len(links),
        )
    seen: set[str] = set()
    for link in links:
        lname = link.get("name")
        if not lname:
            raise ModelFileError(path, "a <link> has no name", element="link")
        if lname in seen:
            raise ModelFileError(
                path, "two links have the same name; rename one", element=f"link '{lname}'"
            )
        seen.add(lname)
    _check_every_number(path, root)
    for link in links:
        lname = link.get("name")
        for inertial in link.findall("inertial"):
            where = f"link '{lname}' / inertial"
            mass = inertial.find("mass")
            if mass is None or mass.get("value") is None:
                raise ModelFileError(path, "an <inertial> needs <mass value=...>", element=where)
            m = _numbers(path, f"{where} / mass", mass.get("value"), 1, default="0")[0]
            if m < 0:
                raise ModelFileError(
                    path,
                    "mass must not be negative; a massless frame has no <inertial> at all",
                    element=f"{where} / mass",
                    value=float(m),
                )
            inertia = inertial.find("inertia")
            if inertia is None:
                raise ModelFileError(
                    path, "an <inertial> needs an <inertia> element", element=where
                )
            for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
                if inertia.get(key) is None:
                    raise ModelFileError(
                        path, f"<inertia> lacks the attribute {key}", element=f"{where} / inertia"
                    )
                _numbers(path, f"{where} / inertia / {key}", inertia.get(key), 1, default="0")
            origin = inertial.find("origin")
            if origin is not None:
                _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
                _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
    seen = set()
    joints = root.findall("joint")
    moving = 0
    for joint in joints:
        jname = joint.get("name")
        if not jname:
            raise ModelFileError(path, "a <joint> has no name", element="joint")
        where = f"joint '{jname}'"
        if jname in seen:
            raise ModelFileError(path, "two joints have the same name; rename one", element=where)
        seen.add(jname)
        jtype = joint.get("type")
        if jtype in UNSUPPORTED_TYPES:
            raise ModelStructureError(
                path,
                f"a '{jtype}' joint inside the tree is not supported (a free-flying root is "
                "bgcrane.load(path, floating=True) / validate --floating, without this joint)",
                element=where,
                value=jtype,
            )
        if jtype not in (*MOVING_TYPES, "fixed"):
            raise ModelFileError(
                path,
                "unknown joint type (expected revolute, continuous, prismatic or fixed)",
                element=where,
                value=jtype,
            )
        for tag in ("parent", "child"):
            el = joint.find(tag)
            if el is None or not el.get("link"):
                raise ModelFileError(path, f"a joint needs <{tag} link=...>", element=where)
        origin = joint.find("origin")
        if origin is not None:
            _numbers(path, f"{where} / origin / xyz", origin.get("xyz"), 3, default="0 0 0")
            _numbers(path, f"{where} / origin / rpy", origin.get("rpy"), 3, default="0 0 0")
        axis_el = joint.find("axis")
        if jtype in MOVING_TYPES:
            axis = _numbers(
                path,
                f"{where} / axis",
                None if axis_el is None else axis_el.get("xyz"),
                3,
                default="1 0 0",
            )
            if np.linalg.norm(axis) < 1e-9:
                raise ModelFileError(
                    path,
                    "the joint axis has zero length; give the direction it turns or slides "
                    'about, e.g. <axis xyz="0 0 1"/>',
                    element=f"{where} / axis",
                    value=axis_el.get("xyz"),
                )
        if jtype in MOVING_TYPES:
            moving += 1
            if moving > MAX_DOF:
                raise ModelStructureError(
                    path,
                    f"more than {MAX_DOF} moving joints; bgcrane checks trees of at most "
                    f"{MAX_DOF} degrees of freedom",
                    element=where,
                )
        limit = joint.find("limit")
        if jtype in ("revolute", "prismatic") and (
            limit is None or limit.get("effort") is None or limit.get("velocity") is None
        ):
            raise ModelFileError(
                path,
                f"a {jtype} joint needs <limit effort=... velocity=...> (the URDF specification "
                "requires it, and Pinocchio's parser refuses the file without it); use a "
                "'continuous' joint for an unlimited revolute",
                element=f"{where} / limit",
            )
        if limit is not None:
            lim = {}
            for key in ("lower", "upper", "effort", "velocity"):
                if limit.get(key) is not None:
                    lim[key] = _numbers(
                        path, f"{where} / limit / {key}", limit.get(key), 1, default="0"
                    )[0]
            for key in ("effort", "velocity"):
                if lim.get(key, 0.0) < 0.0:
                    raise ModelFileError(
                        path,
                        f"the {key} limit must not be negative",
                        element=f"{where} / limit / {key}",
                        value=limit.get(key),
                    )
            if jtype != "continuous" and lim.get("lower", 0.0) > lim.get("upper", 0.0):
                raise ModelFileError(
                    path,
                    "the lower limit is above the upper limit; swap them",
                    element=f"{where} / limit",
                    value=f"lower={limit.get('lower', '0')} upper={limit.get('upper', '0')}",
                )


def _merge(
    parts: list[tuple[float, np.ndarray, np.ndarray]],
) -> tuple[float, np.ndarray, np.ndarray]:
    """Combine (mass, com, inertia about com), all in one frame, into one rigid body."""
    mass = sum(m for m, _, _ in parts)
    if mass == 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros((3, 3))
    for m, c, i_c in parts:
        d = c - com
        inertia += i_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _child_order(joints: list) -> list:
    """A link's child joints in the order they are walked: by joint name, as urdfdom (whose
    tree Pinocchio's URDF parser walks) keeps them in a map by name, whatever the file's
    order (tests/test_loader.py holds the joint order to Pinocchio's on a tree)."""
    return sorted(joints, key=lambda j: j.name)


def load_chain(path: str | os.PathLike) -> Chain:
    """Load a fixed-base kinematic tree (a serial chain, or branches) from a URDF file.

    Moving joints (revolute, continuous, prismatic) form a tree, numbered depth first in the
    file's order as Pinocchio numbers them; fixed joints may hang anywhere, and their child
    links merge into the body they are welded to, as in Pinocchio. A link without
    ``<inertial>`` is a massless frame. A ``<mimic>`` joint stays an independent degree of
    freedom (Pinocchio's default); its coupling is recorded in :attr:`Joint.mimic`. Meshes are
    not read. An inertia no body could have (not positive semi-definite, breaking the
    triangle inequality, or without mass) is loaded as written, as Pinocchio loads it:
    :mod:`bgcrane.rigid.plausibility` judges it, and ``validate`` reports it as a failed check.

    Args:
        path: the URDF file.

    Returns:
        The chain.

    Raises:
        ModelFileError: the file is missing, not XML, or holds a bad value.
        ModelStructureError: a loop, several roots, a floating or planar joint, or a mimic
            joint naming a joint that does not move.
    """
    path = str(path)
    root, data = parse_xml_safely(path)
    _check_raw_tree(path, root)
    import yourdfpy  # after the checks: a bad file is refused without the slow import

    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except (ValueError, TypeError, AttributeError, KeyError, IndexError) as exc:
        raise ModelFileError(path, f"yourdfpy could not read the URDF: {exc}") from None
    robot = urdf.robot
    links = {link.name: link for link in robot.links}
    if len(links) != len(robot.links):
        raise ModelFileError(path, "two links have the same name")
    joints_by_child: dict[str, object] = {}
    children: dict[str, list] = {name: [] for name in links}
    for j in robot.joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ModelFileError(
                    path,
                    "joint refers to a link that does not exist",
                    element=f"joint '{j.name}'",
                    value=end,
                )
        if j.child in joints_by_child:
            raise ModelStructureError(
                path,
                f"link '{j.child}' is the child of two joints ('{joints_by_child[j.child].name}'"
                f" and '{j.name}'): a kinematic loop; a URDF must be a tree, remove one of them",
                element=f"joint '{j.name}'",
            )
        joints_by_child[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in joints_by_child]
    if not roots:
        raise _find_cycle(path, joints_by_child, next(iter(links)))
    if len(roots) > 1:
        raise ModelStructureError(
            path, "the links do not form one tree (several roots)", value=roots
        )
    base = roots[0]

    # Walk the tree depth first: each link gets (owner body index or -1, pose in the owner
    # frame); a moving joint is numbered when its child is reached, so that the numbering is
    # depth first (a body before its subtree), as Pinocchio's URDF parser numbers joints.
    owner: dict[str, tuple[int, np.ndarray]] = {base: (-1, np.eye(4))}
    moving: list = []
    stack: list = [(base, None, None)]  # (link, the moving joint reaching it, its origin)
    visited = set()
    order: list[str] = []
    while stack:
        name, via, via_origin = stack.pop()
        if name in visited:
            raise ModelStructureError(path, "a kinematic loop", element=f"link '{name}'")
        visited.add(name)
        order.append(name)
        if via is not None:
            moving.append((via, via_origin))
            owner[name] = (len(moving) - 1, np.eye(4))
        body_idx, pose = owner[name]
        for j in reversed(_child_order(children[name])):  # the first child is popped first
            origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
            if j.type == "fixed":
                owner[j.child] = (body_idx, pose @ origin)
                stack.append((j.child, None, None))
            else:
                stack.append((j.child, j, pose @ origin))
    if len(visited) != len(links):
        raise _find_cycle(path, joints_by_child, min(set(links) - visited))

    # The order of `moving` is depth first (a parent body before its children), the order
    # Pinocchio's URDF parser gives its joints; the parent of moving joint i is the body its
    # parent link is welded to.
    joints: list[Joint] = []
    parents: list[int] = []
    names = {j.name for j, _ in moving}
    for j, origin in moving:
        parents.append(owner[j.parent][0])
        mimic = None
        if getattr(j, "mimic", None) is not None:
            if j.mimic.joint not in names:
                raise ModelStructureError(
                    path,
                    "mimics a joint that is not a moving joint of the URDF",
                    element=f"joint '{j.name}' / mimic",
                    value=j.mimic.joint,
                )
            mult, off = j.mimic.multiplier, j.mimic.offset
            mimic = (j.mimic.joint, 1.0 if mult is None else float(mult),
                     0.0 if off is None else float(off))  # fmt: skip
        axis = np.asarray(j.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        lim = j.limit
        lower = upper = effort = velocity = None
        if lim is not None:
            effort, velocity = lim.effort, lim.velocity
            if j.type != "continuous":
                lower, upper = lim.lower, lim.upper
        joints.append(
            Joint(
                name=j.name,
                type=j.type,
                origin=origin,
                axis=axis,
                lower=lower,
                upper=upper,
                effort=effort,
                velocity=velocity,
                mimic=mimic,
                damping=float(getattr(j.dynamics, "damping", None) or 0.0),
            )
        )

    parts: dict[int, list] = {i: [] for i in range(-1, len(moving))}
    members: dict[int, list[str]] = {i: [] for i in range(-1, len(moving))}
    for name in order:
        body_idx, pose = owner[name]
        members[body_idx].append(name)
        inertial = links[name].inertial
        if inertial is None or inertial.mass is None:
            continue
        mass = float(inertial.mass)
        inertia = np.asarray(inertial.inertia, dtype=float)
        frame = pose @ (np.eye(4) if inertial.origin is None else np.asarray(inertial.origin))
        rot = frame[:3, :3]
        parts[body_idx].append((mass, frame[:3, 3].copy(), rot @ inertia @ rot.T))
    bodies = []
    for i, (j, _) in enumerate(moving):
        mass, com, inertia = _merge(parts[i])
        bodies.append(
            Body(
                name=j.child, mass_kg=mass, com_m=com, inertia_com=inertia, links=tuple(members[i])
            )
        )
    mass, com, inertia = _merge(parts[-1])
    base_body = Body(
        name=base, mass_kg=mass, com_m=com, inertia_com=inertia, links=tuple(members[-1])
    )
    frames = {
        name: Frame(name=name, body=owner[name][0], placement=owner[name][1]) for name in order
    }
    if not joints:
        raise ModelStructureError(path, "the URDF has no moving joint")
    return Chain(
        name=robot.name,
        path=path,
        joints=tuple(joints),
        bodies=tuple(bodies),
        frames=frames,
        base_link=base,
        parents=tuple(parents),
        base_body=base_body,
    )
