"""LaTeX formulas as typed in papers and reports, read into the audit's Python expressions.

Why not SymPy's ``parse_latex``: its ANTLR backend needs ``antlr4-python3-runtime`` 4.11
exactly, which the package registries this project installs from do not carry (4.13 only),
and its Lark backend (SymPy 1.14) refuses what engineers write: ``\\dot{\\theta}_1``,
subscripts of more than one character (``s_{12}``, ``I_{y2}``), a function after a power
(``l_1^2 \\cos\\theta_2``). This reader covers that subset of LaTeX exactly and turns it into
a Python expression over named symbols, which the audit evaluates and edits; SymPy then writes
a corrected formula back as LaTeX (:func:`to_latex`).

The name of a symbol is its LaTeX with backslashes, braces and underscores removed and a
``d`` / ``dd`` prefix for ``\\dot`` / ``\\ddot``: ``\\theta_1`` → ``theta1``,
``\\dot{\\theta}_1`` → ``dtheta1``, ``\\ddot{\\theta}_1`` → ``ddtheta1``, ``m_2`` → ``m2``,
``I_{y2}`` → ``Iy2``, ``s_{12}`` → ``s12``; so that it is the identifier an ``expr`` would use.

Grammar (implicit multiplication binds like ``*``; ``^`` binds tighter than a unary minus):
sums of products of signed powers of atoms; an atom is a number, a symbol, ``(…)``,
``\\left(…\\right)``, ``[…]``, ``{…}``, ``\\frac{a}{b}``, ``\\sqrt{a}``, or a function
``\\sin \\cos \\tan \\arctan \\exp \\ln \\log`` of a parenthesized or braced argument or of the
next power (``\\sin\\theta_1``, ``\\sin^2\\theta_1``). ``\\cdot`` and ``\\times`` multiply;
``\\,`` ``\\;`` ``\\!`` ``\\quad`` are space.
"""

from __future__ import annotations

import ast
import functools
import re
from dataclasses import dataclass, field

__all__ = ["LatexError", "ParsedLatex", "parse_latex", "symbol_name", "to_latex"]

GREEK = (
    "alpha beta gamma delta epsilon varepsilon zeta eta theta vartheta iota kappa lambda mu nu "
    "xi pi rho sigma tau upsilon phi varphi chi psi omega Gamma Delta Theta Lambda Xi Pi Sigma "
    "Phi Psi Omega"
).split()
FUNCTIONS = {
    "sin": "sin",
    "cos": "cos",
    "tan": "tan",
    "arctan": "arctan",
    "exp": "exp",
    "ln": "log",
    "log": "log",
    "sqrt": "sqrt",
}
_SPACE = {",", ";", "!", "quad", "qquad", " ", ":"}
_TOKEN = re.compile(
    r"\s+|(?P<num>\d+\.\d*|\.\d+|\d+)|(?P<cmd>\\(?:[A-Za-z]+|.))|(?P<chr>[A-Za-z])|(?P<op>[-+*/^_(){}\[\]=|'])"
)


#: What a marked term is written as (:data:`validate.audit.mathsvg.MARK` draws it as a box).
MARK_TEX = r"\MARK"


class LatexError(ValueError):
    """The LaTeX cannot be read: the message says where (character offset) and why."""


@dataclass
class ParsedLatex:
    """A formula read from LaTeX.

    Attributes:
        expr: the Python expression (over symbol names, ``sin``, ``cos``, ``sqrt``, ``pi``...).
        names: symbol name → its LaTeX (``'dtheta1'`` → ``'\\dot{\\theta}_{1}'``), for writing
            a corrected formula back in the user's notation.
    """

    expr: str
    names: dict[str, str] = field(default_factory=dict)


def _tokens(text: str) -> list[tuple[str, str, int]]:
    out, pos = [], 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            raise LatexError(f"cannot read {text[pos]!r} at character {pos}")
        if m.lastgroup is not None:
            kind = m.lastgroup
            value = m.group(kind)
            if kind == "cmd" and value[1:] in _SPACE:
                pass
            else:
                out.append((kind, value, pos))
        pos = m.end()
    return out


def symbol_name(base: str, subscript: str = "", dots: int = 0) -> str:
    """The identifier of a LaTeX symbol (module docstring): ('theta', '1', 1) → 'dtheta1'."""
    return "d" * dots + base + subscript


class _Parser:
    def __init__(self, text: str):
        self.text = text
        self.toks = _tokens(text)
        self.i = 0
        self.names: dict[str, str] = {}

    # ------------------------------------------------------------------ helpers
    def peek(self, k: int = 0):
        j = self.i + k
        return self.toks[j] if j < len(self.toks) else ("end", "", len(self.text))

    def take(self):
        tok = self.peek()
        self.i += 1
        return tok

    def expect(self, value: str):
        tok = self.take()
        if tok[1] != value:
            raise LatexError(
                f"expected '{value}' at character {tok[2]}, found {tok[1] or 'the end'!r}"
            )
        return tok

    def group_text(self) -> str:
        """The raw content of ``{…}`` or a single token (for subscripts)."""
        tok = self.peek()
        if tok[1] == "{":
            self.take()
            parts = []
            depth = 1
            while True:
                t = self.take()
                if t[0] == "end":
                    raise LatexError(f"unclosed '{{' in a subscript at character {tok[2]}")
                if t[1] == "{":
                    depth += 1
                elif t[1] == "}":
                    depth -= 1
                    if depth == 0:
                        break
                parts.append(t[1].lstrip("\\") if t[0] == "cmd" else t[1])
            return "".join(parts)
        t = self.take()
        if t[0] == "end":
            raise LatexError("a subscript is missing at the end")
        return t[1].lstrip("\\")

    # ------------------------------------------------------------------ grammar
    def parse(self) -> str:
        expr = self.sum()
        tok = self.peek()
        if tok[0] != "end":
            raise LatexError(f"unexpected '{tok[1]}' at character {tok[2]}")
        return expr

    def sum(self) -> str:
        out = self.product()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            out = f"{out} {op} {self.product()}"
        return out

    def starts_factor(self) -> bool:
        kind, value, _ = self.peek()
        if kind in ("num", "chr"):
            return True
        if kind == "op":
            return value in ("(", "[", "{")
        if kind == "cmd":  # anything but an operator or a closing \right starts a factor
            return value[1:] not in ("cdot", "times", "right")
        return False

    def product(self) -> str:
        out = self.signed()
        while True:
            _kind, value, _ = self.peek()
            if value in ("*", r"\cdot", r"\times"):
                self.take()
                out = f"{out}*{self.signed()}"
            elif value == "/":
                self.take()
                out = f"{out}/{self.signed()}"
            elif self.starts_factor():
                out = f"{out}*{self.power()}"
            else:
                return out

    def signed(self) -> str:
        if self.peek()[1] == "-":
            self.take()
            return f"(-{self.signed()})"
        if self.peek()[1] == "+":
            self.take()
            return self.signed()
        return self.power()

    def power(self) -> str:
        base = self.atom()
        if self.peek()[1] == "^":
            self.take()
            exp = self.braced_or_atom()
            return f"({base})**({exp})"
        return base

    def braced_or_atom(self) -> str:
        if self.peek()[1] == "{":
            self.take()
            inner = self.sum()
            self.expect("}")
            return inner
        if self.peek()[1] == "-":
            self.take()
            return f"-{self.atom()}"
        return self.atom()

    def atom(self) -> str:
        kind, value, pos = self.peek()
        if kind == "num":
            self.take()
            return value
        if value in ("(", "["):
            self.take()
            inner = self.sum()
            self.expect(")" if value == "(" else "]")
            return f"({inner})"
        if value == "{":
            self.take()
            inner = self.sum()
            self.expect("}")
            return f"({inner})"
        if kind == "cmd":
            name = value[1:]
            if name == "left":
                self.take()
                opener = self.take()[1]
                closer = {"(": ")", "[": "]", r"\{": r"\}", "|": "|"}.get(opener)
                if closer is None:
                    raise LatexError(f"\\left{opener} at character {pos} is not supported")
                inner = self.sum()
                self.expect(r"\right")
                self.expect(closer)
                return f"abs({inner})" if opener == "|" else f"({inner})"
            if name == "frac":
                self.take()
                num = self.braced_or_atom()
                den = self.braced_or_atom()
                return f"(({num})/({den}))"
            if name == "sqrt":
                self.take()
                return f"sqrt({self.braced_or_atom()})"
            if name in FUNCTIONS:
                self.take()
                power = None
                if self.peek()[1] == "^":  # \sin^2 x = (sin x)^2
                    self.take()
                    power = self.braced_or_atom()
                if self.peek()[1] in ("(", "{"):
                    arg = self.atom()
                elif self.peek()[1] == r"\left":
                    arg = self.atom()
                else:
                    arg = self.power()
                call = f"{FUNCTIONS[name]}({arg})"
                return f"({call})**({power})" if power is not None else call
            if name == "pi":
                self.take()
                return "pi"
            if name in ("dot", "ddot"):
                self.take()
                dots = 1 if name == "dot" else 2
                _inner_kind, inner, _ = self.peek()
                if inner == "{":
                    self.take()
                    base_tok = self.take()
                    self.expect("}")
                else:
                    base_tok = self.take()
                base = base_tok[1].lstrip("\\")
                if base_tok[0] not in ("chr", "cmd") or (
                    base_tok[0] == "cmd" and base not in GREEK
                ):
                    raise LatexError(
                        f"\\{name} of '{base_tok[1]}' at character {pos}: a symbol is expected"
                    )
                return self.symbol(base, base_tok[1], dots, pos)
            if name in ("mathrm", "mathit"):
                self.take()
                text = self.group_text()
                if not re.fullmatch(r"[A-Za-z][A-Za-z0-9]*", text):
                    raise LatexError(
                        f"\\{name}{{{text}}} at character {pos}: letters and digits only"
                    )
                return self.symbol(text, f"\\{name}{{{text}}}", 0, pos)
            if name in GREEK:
                self.take()
                return self.symbol(name, value, 0, pos)
            raise LatexError(f"unknown command '{value}' at character {pos}")
        if kind == "chr":
            self.take()
            return self.symbol(value, value, 0, pos)
        raise LatexError(f"unexpected {value or 'end of formula'!r} at character {pos}")

    def symbol(self, base: str, base_latex: str, dots: int, pos: int) -> str:
        sub = ""
        if self.peek()[1] == "_":
            self.take()
            sub = self.group_text()
            if not re.fullmatch(r"[A-Za-z0-9]*", sub):
                raise LatexError(f"subscript {sub!r} at character {pos}: letters and digits only")
        name = symbol_name(base, sub, dots)
        latex = (
            base_latex if not dots else ("\\dot{" if dots == 1 else "\\ddot{") + base_latex + "}"
        )
        if sub:
            latex += "_{" + sub + "}"
        self.names.setdefault(name, latex)
        return name


def parse_latex(text: str) -> ParsedLatex:
    """Read a LaTeX formula (module docstring) into a Python expression.

    Raises:
        LatexError: what cannot be read, and where.
    """
    text = text.strip().strip("$").strip()
    if not text:
        raise LatexError("the formula is empty")

    p = _Parser(text)
    expr = p.parse()
    return ParsedLatex(ast.unparse(ast.parse(expr, mode="eval")), p.names)


def to_latex(expr: str, names: dict[str, str] | None = None) -> str:
    """A Python formula expression as LaTeX through SymPy, symbols written as the user wrote
    them (``names``: identifier → LaTeX; others by SymPy's default)."""
    import sympy

    local = {n: sympy.Symbol(n) for n in _identifiers(expr)}
    local.update(
        {
            "sin": sympy.sin,
            "cos": sympy.cos,
            "tan": sympy.tan,
            "sqrt": sympy.sqrt,
            "arctan": sympy.atan,
            "atan2": sympy.atan2,
            "exp": sympy.exp,
            "log": sympy.log,
            "pi": sympy.pi,
            "abs": sympy.Abs,
            "mat": sympy.Matrix,
        }
    )
    local.update(_sympy_helpers())
    value = sympy.sympify(expr, locals=local, rational=True)
    symbol_names = {local[n]: tex for n, tex in (names or {}).items() if n in local}
    return sympy.latex(value, symbol_names=symbol_names)


@functools.cache
def _sympy_helpers() -> dict[str, object]:
    """SymPy stand-ins of the marker ``MARK`` (a term a correction changed) and of the seed's
    matrix helpers (``bgcrane.io.seed_published.HELPERS``), printed as the seed writes them:
    ``matvec(A, x)`` as A x, ``T_(A)`` as Aᵀ, ``bilinear(x, A, y)`` as xᵀ A y, ``quad(A, x)`` as
    xᵀ A x, ``matmul`` as a product, ``sum_links(x)`` as Σᵢ x, ``vec`` as a column."""
    import sympy
    from sympy.printing.precedence import PRECEDENCE
    from sympy.printing.precedence import precedence as prec_of

    def matrix(x):
        if not isinstance(x, list | tuple):
            return x
        try:
            return sympy.ImmutableMatrix(x)
        except ValueError:  # rows of different lengths (as the seed prints one): as printed
            return Ragged(*[sympy.Tuple(*r) if isinstance(r, list | tuple) else r for r in x])

    def tex(printer, x, level=PRECEDENCE["Mul"]):
        return printer.parenthesize(x, level, strict=True)

    class MARK(sympy.Function):
        nargs = 1

        @classmethod
        def eval(cls, x):
            if x == 0:
                return sympy.S.Zero
            if getattr(x, "could_extract_minus_sign", lambda: False)():
                return -cls(-x)  # the term marked, its new sign before it
            return None

        @property
        def precedence(self):
            return prec_of(self.args[0])

        def _latex(self, printer, exp=None):
            out = MARK_TEX + "{" + printer._print(self.args[0]) + "}"
            return out if exp is None else f"{out}^{{{exp}}}"

    class Ragged(sympy.Function):
        def _latex(self, printer, exp=None):
            rows = [
                " & ".join(printer._print(c) for c in getattr(r, "args", (r,))) for r in self.args
            ]
            return r"\left[\begin{matrix}" + r" \\ ".join(rows) + r"\end{matrix}\right]"

    class _Helper(sympy.Function):
        precedence = PRECEDENCE["Mul"]
        form = ""

        def _latex(self, printer, exp=None):
            out = self._tex(printer)
            return out if exp is None else rf"\left({out}\right)^{{{exp}}}"

        def _tex(self, printer):
            args = [tex(printer, a) for a in self.args]
            if self.form == "T":
                return rf"{tex(printer, self.args[0], PRECEDENCE['Pow'])}^{{T}}"
            if self.form == "bilinear":
                return rf"{tex(printer, self.args[0], PRECEDENCE['Pow'])}^{{T}} {args[1]} {args[2]}"
            if self.form == "quad":
                return rf"{tex(printer, self.args[1], PRECEDENCE['Pow'])}^{{T}} {args[0]} {args[1]}"
            if self.form == "sum":
                return rf"\sum_{{i}} {args[0]}"
            return " ".join(args)

    def helper(form):
        cls = type(f"seed_{form}", (_Helper,), {"form": form})
        return lambda *a: cls(*[matrix(x) for x in a])

    return {
        "MARK": lambda x: MARK(matrix(x)),
        "matvec": helper("product"),
        "matmul": helper("product"),
        "T_": helper("T"),
        "bilinear": helper("bilinear"),
        "quad": helper("quad"),
        "sum_links": helper("sum"),
        "vec": lambda *e: sympy.ImmutableMatrix([[matrix(x)] for x in e]),
        "mat": matrix,
    }


def _identifiers(expr: str) -> set[str]:

    return {n.id for n in ast.walk(ast.parse(expr, mode="eval")) if isinstance(n, ast.Name)} - {
        "sin",
        "cos",
        "tan",
        "sqrt",
        "arctan",
        "atan2",
        "exp",
        "log",
        "pi",
        "abs",
        "mat",
        *_sympy_helpers(),
    }
