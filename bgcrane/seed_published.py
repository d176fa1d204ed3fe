"""The seed's printed formulas, encoded verbatim (apparent errors included) for the audit.

Every equation that the seed prints for its systems (sections 2.1, 2.2, 2.3, 3.1, 4, 5 and 6)
is a :class:`Formula`: its section, the quantity it claims to give, the printed LaTeX, a Python
transliteration of the printed expression and a note on how each ambiguous symbol was read.
Nothing here is corrected: ``validate.audit`` evaluates these expressions with symbols bound from
the shipped geometry and decides, by computation, which ones agree with the engines.

Expressions are plain Python over named symbols (arrays whose first axis is the sample) and the
helpers of :data:`HELPERS`; equations printed as ``lhs = rhs`` with no single quantity on one
side are written as the residual ``lhs - rhs`` (``kind='residual'``), which must vanish.

Symbol names used throughout (each formula's ``reading`` says how the seed's symbol maps):

* ``th1, th2, th3`` joint angles θᵢ [rad], ``td1..`` rates θ̇ᵢ [rad/s], ``tdd1..`` θ̈ᵢ [rad/s²];
  ``s1 = sin θ1``, ``c12 = cos(θ1 + θ2)``, ``s23 = sin(θ2 + θ3)`` and so on;
* ``th``, ``td``, ``tdd`` the vectors θ, θ̇, θ̈ (shape (S, n)); ``E`` external efforts;
* masses ``m*`` [kg], lengths ``l*`` (joint to joint) and ``r*`` (joint to COM) [m], inertias
  ``I*`` [kg m²], ``g`` = 9.81 m/s².
"""

from __future__ import annotations

import ast
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .errors import BgcraneError

__all__ = [
    "FORMULAS",
    "HELPERS",
    "SECTIONS",
    "Formula",
    "PrintedShapeError",
    "UndefinedSymbolError",
    "evaluate_expression",
    "formula",
    "formulas_in_section",
]

#: The sections whose printed formulas are encoded here.
SECTIONS = ("2.1", "2.2", "2.3", "3.1", "4", "5", "6")


class PrintedShapeError(BgcraneError):
    """A printed matrix or vector cannot be formed as printed (ragged rows, mismatched sizes)."""


class UndefinedSymbolError(BgcraneError):
    """A printed formula uses a symbol that the seed never defines (and no binding was given).

    Attributes:
        symbol: the symbol's name.
    """

    def __init__(self, symbol: str):
        self.symbol = symbol
        super().__init__(f"symbol '{symbol}' is not defined")


# ---------------------------------------------------------------------------- helpers
def _samples(*xs) -> int | None:
    for x in xs:
        a = np.asarray(x)
        if a.ndim >= 1:
            return a.shape[0]
    return None


def _expand(x, ndim: int) -> np.ndarray:
    """Insert axes after the sample axis until ``x`` has ``ndim`` axes (for per-link stacks)."""
    a = np.asarray(x, dtype=float)
    while a.ndim < ndim:
        a = a[:, None, ...] if a.ndim >= 1 else a[None]
    return a


def vec(*entries) -> np.ndarray:
    """A printed column vector from its entries (scalars or (S,) arrays), shape (S, k)."""
    arrs = np.broadcast_arrays(*[np.asarray(e, dtype=float) for e in entries])
    return np.stack(arrs, axis=-1)


def mat(rows) -> np.ndarray:
    """A printed matrix from nested rows of entries, shape (S, r, c) (or (r, c) if constant).

    A row printed with extra trailing entries that are all zero is read without them (the seed
    prints a 3x3 matrix with a first row of four zeros); any other ragged matrix raises.

    Raises:
        PrintedShapeError: rows of different lengths.
    """
    if isinstance(rows, np.ndarray):
        return rows
    rows = [list(r) for r in rows]
    width = min(len(r) for r in rows)
    for r in rows:
        extra = r[width:]
        if any(np.any(np.asarray(e, dtype=float) != 0.0) for e in extra):
            raise PrintedShapeError(f"printed matrix has rows of lengths {[len(x) for x in rows]}")
    trimmed = [r[:width] for r in rows]
    flat = np.broadcast_arrays(*[np.asarray(e, dtype=float) for r in trimmed for e in r])
    shape = flat[0].shape
    out = np.stack(flat, axis=-1).reshape((*shape, len(rows), width))
    return out


def _vector(x) -> np.ndarray:
    if isinstance(x, list | tuple):
        return vec(*x)
    return np.asarray(x, dtype=float)


def matvec(a, x) -> np.ndarray:
    """Matrix times vector, ``a`` (S, ..., r, c) and ``x`` (S, c) or a printed list of entries.

    Returns:
        Shape (S, ..., r).

    Raises:
        PrintedShapeError: the matrix has c columns and the vector another length.
    """
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    x = _vector(x)
    if x.ndim == 0:
        x = np.broadcast_to(x, a.shape[-1:])
    if x.shape[-1] != a.shape[-1]:
        raise PrintedShapeError(
            f"a matrix with {a.shape[-1]} columns times a vector of {x.shape[-1]} entries"
        )
    if a.ndim == 2 and x.ndim == 1:
        return a @ x
    nd = max(a.ndim - 1, x.ndim)
    if a.ndim - 1 < nd:
        a = _expand(a, nd + 1)
    x = _expand(x, nd) if x.ndim > 1 else x
    return np.einsum("...ij,...j->...i", a, x)


def quad(a, x) -> np.ndarray:
    """The quadratic form xᵀ a x, ``a`` (S, ..., n, n), ``x`` (S, n) or (S, ..., n)."""
    return bilinear(x, a, x)


def bilinear(x, a, y) -> np.ndarray:
    """xᵀ a y with ``a`` (S, ..., n, n) and ``x``, ``y`` (S, n) or (S, ..., n), shape (S, ...)."""
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    x, y = _vector(x), _vector(y)
    nd = a.ndim - 1
    x = _expand(x, nd) if x.ndim > 1 else x
    y = _expand(y, nd) if y.ndim > 1 else y
    return np.einsum("...i,...ij,...j->...", x, a, y)


def T_(a) -> np.ndarray:
    """Transpose of a matrix (last two axes)."""
    a = mat(a) if isinstance(a, list | tuple) else np.asarray(a, dtype=float)
    return np.swapaxes(a, -1, -2)


def matmul(*arrays) -> np.ndarray:
    """Product of matrices (last two axes), left to right."""
    out = np.asarray(arrays[0], dtype=float)
    for b in arrays[1:]:
        out = np.matmul(out, np.asarray(b, dtype=float))
    return out


def sum_links(x) -> np.ndarray:
    """Σᵢ over the link axis (axis 1, after the sample axis) of a per-link stack."""
    a = np.asarray(x, dtype=float)
    return a.sum(axis=1) if a.ndim >= 2 else a


#: Functions and constants an expression may use besides its symbols.
HELPERS: dict[str, object] = {
    "sin": np.sin,
    "cos": np.cos,
    "tan": np.tan,
    "exp": np.exp,
    "log": np.log,
    "abs": np.abs,
    "sqrt": np.sqrt,
    "arctan": np.arctan,
    "atan2": np.arctan2,
    "pi": np.pi,
    "vec": vec,
    "mat": mat,
    "matvec": matvec,
    "quad": quad,
    "bilinear": bilinear,
    "T_": T_,
    "matmul": matmul,
    "sum_links": sum_links,
}

_CODE_CACHE: dict[str, object] = {}


def evaluate_expression(expr: str, symbols: Mapping[str, object]) -> np.ndarray:
    """Evaluate a formula expression with the given symbols.

    Args:
        expr: Python expression over symbols and :data:`HELPERS`.
        symbols: name -> value (float or array whose first axis is the sample).

    Returns:
        The value as an array.

    Raises:
        UndefinedSymbolError: a name is neither a symbol nor a helper.
        PrintedShapeError: a printed matrix or product cannot be formed.
    """
    code = _CODE_CACHE.get(expr)
    if code is None:
        code = compile(expr, "<seed formula>", "eval")
        _CODE_CACHE[expr] = code
    names = dict(HELPERS)
    names.update(symbols)
    try:
        value = eval(code, {"__builtins__": {}}, names)
    except NameError as exc:
        raise UndefinedSymbolError(getattr(exc, "name", None) or str(exc)) from None
    except ValueError as exc:  # numpy shape errors
        raise PrintedShapeError(str(exc)) from None
    if isinstance(value, list | tuple):
        value = vec(*value)
    return np.asarray(value, dtype=float)


# ---------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Formula:
    """One printed formula of the seed.

    Attributes:
        id: unique id, ``SECTION.name`` (e.g. ``'2.3.M11'``).
        section: the seed section (``'2.2'``).
        quantity: what the formula claims to give, with units.
        printed: the formula as printed (LaTeX, copied from the seed).
        expr: the printed expression in Python, or None when the seed announces the formula but
            prints nothing to evaluate.
        reading: how ambiguous symbols were read (frame, angle and sign conventions).
        system: ``'pendulum'``, ``'arm'``, ``'crane'``, ``'wire'`` or ``'all'`` (general
            formulas checked on every multibody model).
        kind: ``'value'`` (compare with the quantity), ``'angle'`` (compare modulo 2π) or
            ``'residual'`` (an equation ``lhs - rhs`` that must vanish).
        eom: True for an equation of motion (its consequence is simulated by the audit).
    """

    id: str
    section: str
    quantity: str
    printed: str
    expr: str | None
    reading: str
    system: str = "crane"
    kind: str = "value"
    eom: bool = False

    @property
    def symbols(self) -> tuple[str, ...]:
        """The symbol names the expression uses (helpers excluded), sorted."""
        if self.expr is None:
            return ()
        names = {
            n.id for n in ast.walk(ast.parse(self.expr, mode="eval")) if isinstance(n, ast.Name)
        }
        return tuple(sorted(names - set(HELPERS)))

    def evaluate(self, symbols: Mapping[str, object]) -> np.ndarray:
        """The printed expression evaluated with ``symbols`` (see :func:`evaluate_expression`).

        Raises:
            UndefinedSymbolError: a symbol is missing, or nothing is printed (``expr`` None).
        """
        if self.expr is None:
            raise UndefinedSymbolError(self.quantity)
        return evaluate_expression(self.expr, symbols)


# ---------------------------------------------------------------------------- the seed
_ARM_FRAME = (
    "Seed x = world x, seed y = world z minus the shoulder height (models/urdf/arm.urdf: the arm "
    "swings in the vertical x-z plane); θ1 from the horizontal +x axis, positive upward (URDF "
    "axis -y), θ2 relative to link 1; s1 = sin θ1, c12 = cos(θ1 + θ2)."
)
_ARM_SYMBOLS = (
    " l1: shoulder-to-elbow length; r1, r2: joint-to-COM distances; m1, m2 masses; I1, I2: "
    "inertias about each link's COM about the joint-axis direction (URDF iyy)."
)
_CRANE_FRAME = (
    "Links: 1 = column (slew θ1 about z), 2 = boom (θ2 = elevation above the horizontal), 3 = jib "
    "(θ3 relative to the boom, 0 = straight, positive raising); the boom hinge lies on the slew "
    "axis. m2, m3: boom and jib masses; l1: boom length (luff to knuckle); r1, r2: boom and jib "
    "joint-to-COM distances."
)
_CRANE_INERTIA = (
    " Inertia symbols: the seed's link frames have the link axis along y and the hinge axis "
    "along x (I11 uses I_y2 s2² + I_z2 c2²), whereas our URDF has link x along the link and the "
    "hinge along -y; so seed I_x = URDF iyy (about the hinge axis), seed I_y = URDF ixx (about "
    "the link axis), seed I_z = URDF izz; I_z1 = the column's izz (about the slew axis)."
)
_CRANE_C = (
    " C_ijk is read as the coefficient of θ̇_k in entry (i, j) of the printed C(θ, θ̇) matrix, "
    "i.e. the Christoffel symbol c_ijk = ½(∂M_ij/∂θ_k + ∂M_ik/∂θ_j − ∂M_jk/∂θ_i) when C is the "
    "Coriolis matrix (Pinocchio's form)."
)
_CYL = (
    " Figure 13 is not reproduced: θ'_i is read as the interior angle at the hinge of the "
    "triangle (hinge, base mount, rod mount) that the law of cosines for L_i implies, a'_i and "
    "b'_i the hinge-to-base and hinge-to-rod distances; a_i, c_{i.1} the legs of the base mount "
    "from the hinge along and across the parent link (column: vertical, boom: along the boom), "
    "b_i, c_{i.2} those of the rod mount along and across the child link, all as magnitudes "
    "from models/crane_equipment.toml. θ2 is the boom elevation, θ3 the jib angle relative to "
    "the boom (section 4's convention)."
)

_P2_2_M11 = r"m_1 r_1^2 + I_1 + m_2 \left( l_1^2 + r_1^2 + 2 l_1 r_2 c_2 \right) + I_2"
_P2_2_M12 = r"m_2 (l_1 r_2 c_2 + r_2^2) + I_2"
_E2_3_M11 = "m1*r1**2 + I1 + m2*(l1**2 + r1**2 + 2*l1*r2*c2) + I2"
_E2_3_M12 = "m2*(l1*r2*c2 + r2**2) + I2"
_E2_3_M22 = "m2*r2**2 + I2"
_E2_3_DL = (
    "[[-m2*l1*r2*s2*td2 - m1*g*r1*c1 - m2*g*(l1*c1 + r2*c12), m2*l1*r2*s2*td1],"
    " [-m2*l1*r2*s2*(td1 + td2), -m2*g*r2*c12]]"
)
_P2_3_DL = (
    r"\begin{bmatrix} -m_2 l_1 r_2 s_2 \dot{\theta_2} - m_1 g r_1 c_1 - m_2 g (l_1 c_1 + r_2 "
    r"c_{12}) & m_2 l_1 r_2 s_2 \dot{\theta_1} \\ -m_2 l_1 r_2 s_2 \left( \dot{\theta_1} + "
    r"\dot{\theta_2} \right) & -m_2 g r_2 c_{12} \end{bmatrix}"
)
_E4_C112 = (
    "(Iy2 - Iz2 - m2*r1**2)*c2*s2 + (Iy3 - Iz3)*c23*s23 - m3*(l1*c2 + r2*c23)*(l1*s2 + r2*s23)"
)
_E4_C113 = "(Iy3 - Iz3)*c23*s23 - m3*r2*s23*(l1*c2 + r2*c23)"
_E4_G = "[[0, 0, 0, 0], [0, -(m2*g*r1 + m3*g*l1)*c2 - m3*r2*c23, 0], [0, 0, -m3*g*r2*c23]]"

_F: list[Formula] = [
    # ------------------------------------------------------------------ 2.1
    Formula(
        "2.1.lagrange_equation",
        "2.1",
        "Lagrange's equations, residual d/dt ∂L/∂q̇ − ∂L/∂q − E [N m]",
        r"\frac{d}{dt}\frac{\partial L}{\partial \dot{q}_i} - "
        r"\frac{\partial L}{\partial q_i} = E_i",
        "ddt_dL_dqdot - dL_dq - E",
        "q: the joint coordinates; E: the joint efforts; L = T − V. d/dt ∂L/∂q̇ and ∂L/∂q are "
        "bound to their values along the engine's motion.",
        system="all",
        kind="residual",
        eom=True,
    ),
    Formula(
        "2.1.lagrangian",
        "2.1",
        "Lagrangian L [J]",
        r"L(q, \dot{q}) = T(q, \dot{q}) - V(q)",
        "T - V",
        "T: kinetic energy, V: gravity potential (compared up to its additive constant).",
        system="all",
    ),
    # ------------------------------------------------------------------ 2.2
    Formula(
        "2.2.kinetic_energy.parts",
        "2.2",
        "kinetic energy T [J]",
        r"T = \frac{1}{2}mv^2 + \frac{1}{2}I\dot{\theta}^2",
        "(1/2)*m*v**2 + (1/2)*I*td**2",
        "v: speed of the centre of mass; I: inertia about the COM about the hinge axis.",
        system="pendulum",
    ),
    Formula(
        "2.2.kinetic_energy.closed",
        "2.2",
        "kinetic energy T [J]",
        r"T = \frac{1}{6}ml^2\dot{\theta}^2",
        "(1/6)*m*l**2*td**2",
        "l: the rod length (hinge to tip).",
        system="pendulum",
    ),
    Formula(
        "2.2.com_speed",
        "2.2",
        "velocity of the centre of mass along its path, positive with θ̇ [m/s]",
        r"v = \frac{1}{2}l\dot{\theta}",
        "(1/2)*l*td",
        "v read as the signed tangential velocity of the COM (the text puts it in ½ m v²).",
        system="pendulum",
    ),
    Formula(
        "2.2.inertia",
        "2.2",
        "inertia of the link about its COM, about the hinge axis [kg m²]",
        r"I = \frac{1}{12}ml^2",
        "(1/12)*m*l**2",
        "A uniform rod of length l; the reference is the shipped URDF's inertia.",
        system="pendulum",
    ),
    Formula(
        "2.2.potential_energy",
        "2.2",
        "gravity potential V [J] (up to a constant)",
        r"V = -\frac{1}{2} mglcos\theta",
        "-(1/2)*m*g*l*cos(th)",
        "θ from the downward vertical (θ = 0 hangs down; models/urdf/pendulum.urdf, hinge axis "
        "+y), zero of V at the hinge height.",
        system="pendulum",
    ),
    Formula(
        "2.2.ddt_dL_dthetadot",
        "2.2",
        "d/dt ∂L/∂θ̇ [N m]",
        r"\frac{d}{dt}(\frac{\partial L}{\partial \dot{\theta}}) = \frac{1}{3}ml^2\ddot{\theta}",
        "(1/3)*m*l**2*tdd",
        "θ̈: the hinge acceleration.",
        system="pendulum",
    ),
    Formula(
        "2.2.dL_dtheta",
        "2.2",
        "∂L/∂θ [N m]",
        r"\frac{\partial L}{\partial \theta} = \frac{1}{2} mglsin\theta",
        "(1/2)*m*g*l*sin(th)",
        "θ from the downward vertical, as in V.",
        system="pendulum",
    ),
    Formula(
        "2.2.equation_of_motion",
        "2.2",
        "equation of motion, residual [N m] (free swing)",
        r"\frac{1}{3}ml^2\ddot{\theta} - \frac{1}{2}mglsin\theta = 0",
        "(1/3)*m*l**2*tdd - (1/2)*m*g*l*sin(th)",
        "The free pendulum (no joint torque); θ from the downward vertical.",
        system="pendulum",
        kind="residual",
        eom=True,
    ),
    # ------------------------------------------------------------------ 2.3
    Formula(
        "2.3.kinetic_energy",
        "2.3",
        "kinetic energy T [J]",
        r"T(\theta_1, \dot{\theta}_1, \theta_2, \dot{\theta}_2) = \frac{1}{2}m_1v_1^2 + "
        r"\frac{1}{2}l_1\dot{\theta}_1^2 + \frac{1}{2}m_2v_2^2 + \frac{1}{2}l_2\dot{\theta}_2^2",
        "(1/2)*m1*v1**2 + (1/2)*I1*td1**2 + (1/2)*m2*v2**2 + (1/2)*I2*td2**2",
        "The printed l_1, l_2 in the rotational terms are read as the inertias I_1, I_2 (a length "
        "there has the wrong dimension; I and l look alike in the typesetting). v1, v2: COM "
        "speeds; θ̇2 as printed (the rate relative to link 1). " + _ARM_FRAME,
        system="arm",
    ),
    Formula(
        "2.3.x1",
        "2.3",
        "COM 1 position x [m]",
        r"x_{1} = r_{1}c_{1}",
        "r1*c1",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.y1",
        "2.3",
        "COM 1 position y [m]",
        r"y_{1} = r_{1}s_{1}",
        "r1*s1",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.xd1",
        "2.3",
        "COM 1 velocity ẋ [m/s]",
        r"\dot{x_{1}} = -r_{1}s_{1}\dot{\theta}_{1}",
        "-r1*s1*td1",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.yd1",
        "2.3",
        "COM 1 velocity ẏ [m/s]",
        r"\dot{y_{1}} = r_{1}c_{1}\dot{\theta}_{1}",
        "r1*c1*td1",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.x2",
        "2.3",
        "COM 2 position x [m]",
        r"x_{2} = l_{1}c_{1} + r_{2}c_{12}",
        "l1*c1 + r2*c12",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.y2",
        "2.3",
        "COM 2 position y [m]",
        r"y_{2} = l_{1}s_{1} + r_{2}s_{12}",
        "l1*s1 + r2*s12",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.xd2",
        "2.3",
        "COM 2 velocity ẋ [m/s]",
        r"\dot{x_{2}} = -(l_{1}s_{1} + r_{2}s_{12})\dot{\theta}_{1} - r_{2}s_{12}\dot{\theta}_{2}",
        "-(l1*s1 + r2*s12)*td1 - r2*s12*td2",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.yd2",
        "2.3",
        "COM 2 velocity ẏ [m/s]",
        r"\dot{y_{2}} = = (l_{1}c_{1} + r_{2}c_{12})\dot{\theta}_{1} + r_{2}c_{12}\dot{\theta}_{2}",
        "(l1*c1 + r2*c12)*td1 + r2*c12*td2",
        "The doubled '= =' is read as one equals sign. " + _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.potential_energy",
        "2.3",
        "gravity potential V [J] (up to a constant)",
        r"V(\theta_1, \theta_2) = m_1 g r_1 s_1 + m_2 g (l_1 s_1 + r_2 s_{12})",
        "m1*g*r1*s1 + m2*g*(l1*s1 + r2*s12)",
        _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.M11",
        "2.3",
        "mass matrix M[0,0] [kg m²]",
        _P2_2_M11,
        _E2_3_M11,
        "Entry (1,1) of the matrix multiplying θ̈ in the printed d/dt ∂L/∂θ̇. " + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.M12",
        "2.3",
        "mass matrix M[0,1] [kg m²]",
        _P2_2_M12,
        _E2_3_M12,
        "Entry (1,2) of the same matrix. " + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.M21",
        "2.3",
        "mass matrix M[1,0] [kg m²]",
        _P2_2_M12,
        _E2_3_M12,
        "Entry (2,1) of the same matrix. " + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.M22",
        "2.3",
        "mass matrix M[1,1] [kg m²]",
        r"m_2 r_2^2 + I_2",
        _E2_3_M22,
        "Entry (2,2) of the same matrix. " + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.ddt_dL_dthetadot",
        "2.3",
        "d/dt ∂L/∂θ̇ [N m]",
        r"\frac{d}{dt}\frac{\partial L}{\partial \dot{\theta}} = \begin{bmatrix} "
        + _P2_2_M11
        + " & "
        + _P2_2_M12
        + r" \\ "
        + _P2_2_M12
        + r" & m_2 r_2^2 + I_2 \end{bmatrix} "
        r"\begin{bmatrix} \ddot{\theta_1} \\ \ddot{\theta_2} \end{bmatrix}",
        f"matvec([[{_E2_3_M11}, {_E2_3_M12}], [{_E2_3_M12}, {_E2_3_M22}]], [tdd1, tdd2])",
        "The full printed line. " + _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.dL_dtheta",
        "2.3",
        "∂L/∂θ [N m]",
        r"\frac{\partial L}{\partial \theta} = "
        + _P2_3_DL
        + r" \begin{bmatrix} \dot{\theta_1} \\ \ddot{\theta_2} \end{bmatrix}",
        f"matvec({_E2_3_DL}, [td1, tdd2])",
        "As printed, the vector multiplying the matrix is (θ̇1, θ̈2) (a second derivative in the "
        "second entry). " + _ARM_FRAME + _ARM_SYMBOLS,
        system="arm",
    ),
    Formula(
        "2.3.equation_of_motion",
        "2.3",
        "equation of motion, residual [N m]",
        r"\begin{bmatrix} m_{1}r_{1}^{2} + I_{1} + m_{2}(l_{1}^{2} + r_{1}^{2} + 2l_{1}r_{2}c_{2}) "
        r"+ I_{2} & m_{2}(l_{1}r_{2}c_{2} + r_{2}^{2}) + I_{2} \end{bmatrix} \begin{bmatrix} "
        r"\ddot{\theta}_{1} \\ \ddot{\theta}_{2} \end{bmatrix} + "
        + _P2_3_DL
        + r" \begin{bmatrix} \dot{\theta}_{1} \\ \dot{\theta}_{2} \end{bmatrix} = "
        r"\begin{bmatrix} E_{1} \\ E_{2} \end{bmatrix}",
        f"matvec([[{_E2_3_M11}, {_E2_3_M12}]], [tdd1, tdd2]) + matvec({_E2_3_DL}, [td1, td2])"
        " - vec(E1, E2)",
        "As printed, the matrix multiplying θ̈ has one row only. E1, E2: joint torques. "
        + _ARM_FRAME
        + _ARM_SYMBOLS,
        system="arm",
        kind="residual",
        eom=True,
    ),
    # ------------------------------------------------------------------ 3.1
    Formula(
        "3.1.momentum",
        "3.1",
        "generalized momenta p [N m s]",
        r"p_{i} = \frac{\partial L}{\partial \dot{q}_{i}}",
        "dL_dqdot",
        "∂L/∂q̇ evaluated from the model's Lagrangian.",
        system="all",
    ),
    Formula(
        "3.1.generalised_force",
        "3.1",
        "generalised forces e' of the IC-field, ṗ = e' + E [N m]",
        r"e'_{i} = \frac{\partial L}{\partial \dot{q}_{i}}",
        "dL_dqdot",
        "The quantity e' is the one the momentum equation ṗ = e' + E needs.",
        system="all",
    ),
    Formula(
        "3.1.momentum_equation",
        "3.1",
        "momentum equation, residual ṗ − e' − E [N m]",
        r"\dot{p_i} = e_i' + E_i",
        "pdot - (e_prime + E)",
        "e' bound to the generalised force the IC-field needs (its printed definition is audited "
        "as 3.1.generalised_force); ṗ: the rate of the momenta along the engine's motion.",
        system="all",
        kind="residual",
        eom=True,
    ),
    # ------------------------------------------------------------------ 4
    Formula(
        "4.com_velocity",
        "4",
        "velocity of each link's COM (linear; angular), body axes",
        r"v_i = J_i(\theta)\dot{\theta}",
        "matvec(J_i, td)",
        "v_i read as the 6-vector (COM velocity; angular velocity) in the link's principal axes, "
        "as the kinetic energy ½ v_iᵀ M_i v_i needs. The Jacobians J_i are announced ('The "
        "Jacobians:') but not printed. " + _CRANE_FRAME,
    ),
    Formula(
        "4.link_kinetic_energy",
        "4",
        "kinetic energy of each link T_i [J]",
        r"T_i(\theta, \dot{\theta}) = \frac{1}{2} v_i^T M_i v_i",
        "(1/2)*quad(M_i, v_i)",
        "M_i: the 6x6 generalised inertia diag(m_i, m_i, m_i, inertia) in the link's principal "
        "axes at the COM; its 'general form' is announced but not printed. " + _CRANE_FRAME,
    ),
    Formula(
        "4.link_kinetic_energy.jacobian",
        "4",
        "kinetic energy of each link T_i [J]",
        r"T_i(\theta, \dot{\theta}) = \frac{1}{2} \theta_i^T J_i^T(\theta) M_i J_i(\theta) "
        r"\dot{\theta}",
        "(1/2)*bilinear(th, matmul(T_(J_i), M_i, J_i), td)",
        "θ_i^T as printed: the joint-angle vector θ (not θ̇). J_i, M_i as in v_i and T_i above. "
        + _CRANE_FRAME,
    ),
    Formula(
        "4.kinetic_energy",
        "4",
        "kinetic energy T [J]",
        r"T(\theta, \dot{\theta}) = \sum_{i=1}^{n} T_i(\theta, \dot{\theta}) = \frac{1}{2}"
        r"\dot{\theta}^T M(\theta) \dot{\theta}",
        "(1/2)*quad(M, td)",
        "M: the model's mass matrix. " + _CRANE_FRAME,
    ),
    Formula(
        "4.mass_matrix.sum",
        "4",
        "mass matrix M(θ) [kg m²]",
        r"M(\theta) = \sum_{i=1}^{n} J_i^T(\theta) M_i J_i(\theta)",
        "sum_links(matmul(T_(J_i), M_i, J_i))",
        "J_i, M_i as in v_i and T_i. " + _CRANE_FRAME,
    ),
    Formula(
        "4.potential_energy",
        "4",
        "gravity potential V [J]",
        r"V(\theta) = \sum_{i=1}^{n} V_i(\theta) = \sum_{i=1}^{n} m_i g h_i(\theta)",
        "sum_links(m_i*g*h_i)",
        "h_i: height of link i's COM above the world origin (the deck). " + _CRANE_FRAME,
    ),
    Formula(
        "4.lagrangian",
        "4",
        "Lagrangian L [J]",
        r"L(\theta, \dot{\theta}) = \frac{1}{2}\dot{\theta}^{T}M(\theta)\dot{\theta} - "
        r"\sum_{i=1}^{n} m_{i}gh_{i}(\theta)",
        "(1/2)*quad(M, td) - sum_links(m_i*g*h_i)",
        "As in T and V. " + _CRANE_FRAME,
    ),
    Formula(
        "4.I11",
        "4",
        "mass matrix M[0,0] [kg m²]",
        r"I_{11} = \ I_{y2} s_2^2 + I_{y3} s_{23}^2 + I_{z1} + I_{z2} c_2^2 + I_{z3} c_{23}^2 + "
        r"m_2 r_1^2 c_2^2 + m_3 (l_1 c_2 + r_2 c_{23})^2",
        "Iy2*s2**2 + Iy3*s23**2 + Iz1 + Iz2*c2**2 + Iz3*c23**2 + m2*r1**2*c2**2"
        " + m3*(l1*c2 + r2*c23)**2",
        _CRANE_FRAME + _CRANE_INERTIA,
    ),
    Formula(
        "4.I22",
        "4",
        "mass matrix M[1,1] [kg m²]",
        r"I_{22} = I_{x2} + I_{x3} + m_3 l_1^2 + m_2 r_1^2 + m_3 r_2^2 + 2 m_3 l_1 r_2 c_3",
        "Ix2 + Ix3 + m3*l1**2 + m2*r1**2 + m3*r2**2 + 2*m3*l1*r2*c3",
        _CRANE_FRAME + _CRANE_INERTIA,
    ),
    Formula(
        "4.I23",
        "4",
        "mass matrix M[1,2] [kg m²]",
        r"I_{23} = I_{x3} + m_3 r_2^2 + m_3 l_1 r_2 c_3",
        "Ix3 + m3*r2**2 + m3*l1*r2*c3",
        _CRANE_FRAME + _CRANE_INERTIA,
    ),
    Formula(
        "4.I32",
        "4",
        "mass matrix M[2,1] [kg m²]",
        r"I_{32} = I_{x3} + m_3 r_2^2 + m_3 l_1 r_2 c_3",
        "Ix3 + m3*r2**2 + m3*l1*r2*c3",
        _CRANE_FRAME + _CRANE_INERTIA,
    ),
    Formula(
        "4.I33",
        "4",
        "mass matrix M[2,2] [kg m²]",
        r"I_{33} = I_{x3} + m_3 r_2^2",
        "Ix3 + m3*r2**2",
        _CRANE_FRAME + _CRANE_INERTIA,
    ),
    Formula(
        "4.I_zero",
        "4",
        "mass matrix entries M[0,1], M[0,2], M[1,0], M[2,0] [kg m²]",
        r"\text{The non-zero components are: } I_{11}, I_{22}, I_{23}, I_{32}, I_{33}",
        "vec(0, 0, 0, 0)",
        "The entries left out of the list of non-zero components are read as printed zeros.",
    ),
    Formula(
        "4.momentum",
        "4",
        "generalized momenta ∂L/∂θ̇ [N m s]",
        r"\frac{\partial L}{\partial \dot{\theta}} = \frac{\partial T}{\partial \dot{\theta}} = "
        r"I(\theta)\dot{\theta}",
        "matvec(I, td)",
        "I(θ): the mass matrix (its printed entries are audited one by one).",
    ),
    Formula(
        "4.dT_dtheta",
        "4",
        "∂T/∂θ [N m]",
        r"\frac{\partial T}{\partial \theta} = \frac{\partial I(\theta)}{\partial \theta}"
        r"\dot{\theta}_{\iota}",
        "matvec(dI_dtheta, td)",
        "θ̇_ι read as θ̇. ∂I/∂θ read as the matrix the next line defines, C(θ, θ̇) = ∂I/∂θ, whose "
        "printed entries are those of the Christoffel Coriolis matrix (audited as 4.C_*).",
    ),
    Formula(
        "4.C_matrix",
        "4",
        "Coriolis matrix C(θ, θ̇) (Christoffel form) [N m s]",
        r"C(\theta, \dot{\theta}) = \begin{bmatrix} C_{112} * \dot{\theta_2} + C_{113} * "
        r"\dot{\theta_3} & C_{121} * \dot{\theta_1} & C_{131} * \dot{\theta_1} \\ C_{211} * "
        r"\dot{\theta_1} & C_{223} * \dot{\theta_3} & C_{232} * \dot{\theta_2} + C_{233} * "
        r"\dot{\theta_3} \\ C_{311} * \dot{\theta_1} & C_{322} * \dot{\theta_2} & 0 "
        r"\end{bmatrix}",
        "mat([[C112*td2 + C113*td3, C121*td1, C131*td1], [C211*td1, C223*td3, C232*td2 + C233*td3],"
        " [C311*td1, C322*td2, 0]])",
        "C_ijk bound to the Christoffel symbols c_ijk; C_211 is used here but never defined "
        "below ('Where ...' lists no C_211)." + _CRANE_C,
    ),
    Formula(
        "4.C_is_dI_dtheta",
        "4",
        "İ = Σ_k ∂I/∂θ_k θ̇_k, the matrix ∂I/∂θ gives with θ̇ [N m s]",
        r"C(\theta, \dot{\theta}) = \frac{\partial I(\theta)}{\partial \theta}",
        "C",
        "C: the printed matrix, i.e. the Christoffel Coriolis matrix (see 4.C_matrix). ∂I/∂θ is "
        "a 3-index array; the only matrix with θ̇ factors it gives is its contraction with θ̇, "
        "the time derivative İ of the mass matrix.",
    ),
    Formula(
        "4.C112",
        "4",
        "Christoffel symbol c_112 [kg m²]",
        r"C_{112} = (I_{y2} - I_{z2} - m_2 r_1^2)c_2 s_2 + (I_{y3} - I_{z3})c_{23}s_{23} - "
        r"m_3(I_1c_2 + r_2c_{23})(I_1s_2 + r_2s_{23})",
        _E4_C112.replace("l1", "I_1"),
        "I_1 as printed; section 4 defines no I_1 (the same expression in C_121 has l_1)."
        + _CRANE_INERTIA
        + _CRANE_C,
    ),
    Formula(
        "4.C113",
        "4",
        "Christoffel symbol c_113 [kg m²]",
        r"C_{113} = (I_{y3} - I_{z3})c_{23}s_{23} - m_3r_2s_{23}(I_1c_2 + r_2c_{23})",
        _E4_C113.replace("l1", "I_1"),
        "I_1 as printed; section 4 defines no I_1 (the same expression in C_131 has l_1)."
        + _CRANE_INERTIA
        + _CRANE_C,
    ),
    Formula(
        "4.C121",
        "4",
        "Christoffel symbol c_121 [kg m²]",
        r"C_{121} = \left( I_{y2} - I_{z2} - m_2 r_1^2 \right) c_2 s_2 + \left( I_{y3} - "
        r"I_{z3} \right) c_{23} s_{23} - m_3 (l_1 c_2 + r_2 c_{23}) (l_1 s_2 + r_2 s_{23})",
        _E4_C112,
        _CRANE_INERTIA + _CRANE_C,
    ),
    Formula(
        "4.C131",
        "4",
        "Christoffel symbol c_131 [kg m²]",
        r"C_{131} = \left( I_{y3} - I_{z3} \right) c_{23} s_{23} - m_3 r_2 s_{23} (l_1 c_2 + "
        r"r_2 c_{23})",
        _E4_C113,
        _CRANE_INERTIA + _CRANE_C,
    ),
    Formula(
        "4.C223",
        "4",
        "Christoffel symbol c_223 [kg m²]",
        r"C_{223} = -m_3 l_1 r_2 s_3",
        "-m3*l1*r2*s3",
        _CRANE_C,
    ),
    Formula(
        "4.C232",
        "4",
        "Christoffel symbol c_232 [kg m²]",
        r"C_{232} = -m_3 l_1 r_2 s_3",
        "-m3*l1*r2*s3",
        _CRANE_C,
    ),
    Formula(
        "4.C233",
        "4",
        "Christoffel symbol c_233 [kg m²]",
        r"C_{233} = -m_3 l_1 r_2 s_3",
        "-m3*l1*r2*s3",
        "The first of the two printed C_233 lines." + _CRANE_C,
    ),
    Formula(
        "4.C233.repeated",
        "4",
        "Christoffel symbol c_233 [kg m²]",
        r"C_{233} = -m_3 l_1 r_2 s_3",
        "-m3*l1*r2*s3",
        "C_233 is printed twice with the same right-hand side; audited again as printed."
        + _CRANE_C,
    ),
    Formula(
        "4.C311",
        "4",
        "Christoffel symbol c_311 [kg m²]",
        r"C_{311} = \left( I_{z3} - I_{y3} \right) c_{23} s_{23} + m_3 r_2 s_{23} (l_1 c_2 + "
        r"r_2 c_{23})",
        "(Iz3 - Iy3)*c23*s23 + m3*r2*s23*(l1*c2 + r2*c23)",
        _CRANE_INERTIA + _CRANE_C,
    ),
    Formula(
        "4.C322",
        "4",
        "Christoffel symbol c_322 [kg m²]",
        r"C_{322} = m_3 l_1 r_2 s_3",
        "m3*l1*r2*s3",
        _CRANE_C,
    ),
    Formula(
        "4.dV_dtheta",
        "4",
        "∂V/∂θ [N m]",
        r"\frac{\partial V}{\partial \theta} = \begin{bmatrix} 0 & 0 & 0 & 0 \\ 0 & -(m_2 g r_1 "
        r"+ m_3 g l_1) c_2 - m_3 r_2 c_{23} & 0 \\ 0 & 0 & -m_3 g r_2 c_{23} \end{bmatrix} "
        r"\begin{bmatrix} \dot{\theta}_1 \\ \dot{\theta}_2 \\ \dot{\theta}_3 \end{bmatrix}",
        f"matvec({_E4_G}, [td1, td2, td3])",
        "As printed: the matrix multiplies θ̇, and its first row prints four zeros in a "
        "three-column matrix (read as three). V as in section 4 (heights h_i increase with θ2). "
        + _CRANE_FRAME,
    ),
    # ------------------------------------------------------------------ 5
    Formula(
        "5.force",
        "5",
        "wire tension F [N]",
        r"F = k * \Delta z + c_d \dot{z}",
        "k*dz + c_d*zdot",
        "Δz: the wire's elongation beyond its unstretched length, ż its rate (z along the "
        "wire); F: the tension, positive pulling; 'always tensioned' (taut samples only).",
        system="wire",
    ),
    Formula(
        "5.stiffness",
        "5",
        "wire stiffness k [N/m]",
        r"k = \frac{EA}{l}",
        "E*A/l",
        "E: Young's modulus; A: the metallic cross section; l: the unstretched wire length "
        "(models/crane_equipment.toml).",
        system="wire",
    ),
    Formula(
        "5.area",
        "5",
        "metallic cross section A [m²]",
        r"A = 0.6 * \frac{\pi * d^2}{4}",
        "0.6*(pi*d**2)/4",
        "d: the nominal wire diameter.",
        system="wire",
    ),
    Formula(
        "5.damping",
        "5",
        "wire damping c_d [N s/m]",
        r"c_d = 0.25 * 2\sqrt{mk}",
        "0.25*2*sqrt(m*k)",
        "m: the payload mass; k: the wire stiffness; 0.25 the damping ratio.",
        system="wire",
    ),
    # ------------------------------------------------------------------ 6
    Formula(
        "6.gravity_transformer",
        "6",
        "gravity transformer diag(gravity torque on each joint) [N m]",
        r"T(\theta) = \begin{bmatrix} 0 & 0 & 0 \\ 0 & -(m_2gr_1 + m_3gl_1)c_2 - m_3r_2c_{23} & 0 "
        r"\\ 0 & 0 & -m_3gr_2c_{23} \end{bmatrix}",
        "mat([[0, 0, 0], [0, -(m2*g*r1 + m3*g*l1)*c2 - m3*r2*c23, 0], [0, 0, -m3*g*r2*c23]])",
        "An MTF with g already inside maps unit efforts to the joint torques of gravity, so T "
        "must be diag(−∂V/∂θ). " + _CRANE_FRAME,
    ),
    Formula(
        "6.actuator_transformer",
        "6",
        "actuator transformer T(θ): τ = T F (dL/dθ of each actuator)",
        r"T(\theta) = \begin{bmatrix} 1 & 0 & 0 \\ 0 & a'_1b'_1\sin(\theta'_2)/L_1 & 0 \\ 0 & 0 & "
        r"a'_2b'_2\sin(\theta'_3)/L_2 \end{bmatrix}",
        "mat([[1, 0, 0], [0, a1p*b1p*sin(th2p)/L1, 0], [0, 0, a2p*b2p*sin(th3p)/L2]])",
        "F = (slew torque, boom cylinder force, jib cylinder force), a force positive pushing "
        "(extending the cylinder); by virtual work column j of T is the gradient dL_j/dθ." + _CYL,
    ),
    Formula(
        "6.joint_torques",
        "6",
        "joint torques from the actuators τ [N m]",
        r"\tau(\theta) = T(\theta)F",
        "matvec(T, F)",
        "T: the actuator transformer (the model's dL/dθ); F as above.",
    ),
    Formula(
        "6.L1",
        "6",
        "boom cylinder length L_1 [m]",
        r"L_1 = \sqrt{{a_1'}^2 + {b_1'}^2 - 2a_1' b_1' \cos(\theta_2')}",
        "sqrt(a1p**2 + b1p**2 - 2*a1p*b1p*cos(th2p))",
        _CYL,
    ),
    Formula(
        "6.theta2",
        "6",
        "boom elevation θ2 [rad]",
        r"\theta_2 = \arctan\frac{\sin\!\theta_2'}{\cos\!\theta_2'} + \arctan\frac{c_{1.1}}{a_1} "
        r"+ \arctan\frac{c_{1.2}}{b_1} - \frac{\pi}{2}",
        "arctan(sin(th2p)/cos(th2p)) + arctan(c1_1/a1) + arctan(c1_2/b1) - pi/2",
        "arctan of a ratio as printed (the principal value, in (−π/2, π/2))." + _CYL,
        kind="angle",
    ),
    Formula(
        "6.L2",
        "6",
        "jib cylinder length L_2 [m]",
        r"L_2 = \sqrt{{a_2'}^2 + {b_2'}^2 - 2a_2' b_2' \cos(\theta_3')}",
        "sqrt(a2p**2 + b2p**2 - 2*a2p*b2p*cos(th3p))",
        _CYL,
    ),
    Formula(
        "6.theta3",
        "6",
        "jib angle θ3 relative to the boom [rad]",
        r"\theta_3 = \arctan\frac{\sin\!\theta_3'}{\cos\!\theta_3'} + \arctan\frac{c_{2.1}}{a_2} "
        r"- \arctan\frac{c_{2.2}}{b_2} + \pi",
        "arctan(sin(th3p)/cos(th3p)) + arctan(c2_1/a2) - arctan(c2_2/b2) + pi",
        "arctan of a ratio as printed (the principal value, in (−π/2, π/2))." + _CYL,
        kind="angle",
    ),
    Formula(
        "6.tip_jacobian",
        "6",
        "tip velocity Jacobian J(θ) (world axes, jib tip) [m]",
        r"J(\theta) = \begin{bmatrix} -l_1s_1c_{23} - l_2s_1c_2 & -l_1c_1s_{23} - l_2c_1s_2 & "
        r"-l_1c_1s_{23} \\ lc_1c_{23} + l_2c_1c_2 & -l_1s_1s_{23} - l_2s_1s_2 & -l_1s_1s_{23} \\ "
        r"0 & l_1c_{23} + l_2c_2 & l_1c_{23} \end{bmatrix}",
        "mat([[-l1*s1*c23 - l2*s1*c2, -l1*c1*s23 - l2*c1*s2, -l1*c1*s23],"
        " [l1*c1*c23 + l2*c1*c2, -l1*s1*s23 - l2*s1*s2, -l1*s1*s23],"
        " [0, l1*c23 + l2*c2, l1*c23]])",
        "Literal reading: l1 = the boom length (12 m), l2 = the jib length (10 m, knuckle to tip) "
        "as in section 4; the unsubscripted l in entry (2,1) is read as l_1, as in entry (1,1). "
        "Rows: world x, y, z of the tip velocity. " + _CRANE_FRAME,
    ),
    Formula(
        "6.tip_velocity",
        "6",
        "tip velocity v [m/s] (world axes)",
        r"v(\theta) = J(\theta)\dot{\theta}",
        "matvec(J, td)",
        "J: the model's tip Jacobian (the printed one is audited as 6.tip_jacobian).",
    ),
]

#: Every printed formula, by id, in the seed's order.
FORMULAS: dict[str, Formula] = {f.id: f for f in _F}
if len(FORMULAS) != len(_F):  # pragma: no cover - a duplicated id is a programming error
    raise RuntimeError("duplicate formula id in bgcrane.seed_published")


def formula(formula_id: str) -> Formula:
    """The formula with this id.

    Raises:
        InputError: unknown id.
    """
    from .errors import InputError

    try:
        return FORMULAS[formula_id]
    except KeyError:
        raise InputError(
            "formula_id", "an id of bgcrane.seed_published.FORMULAS", repr(formula_id)
        ) from None


def formulas_in_section(section: str) -> list[Formula]:
    """The formulas of one seed section, in the seed's order."""
    return [f for f in _F if f.section == section]
