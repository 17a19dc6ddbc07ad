"""A tape of scalar operations, for code generated per robot.

An algorithm written over :class:`Var` values (and plain floats for the robot's constants)
records each operation once as a line ``tN = a op b`` of straight-line Python. Operations on
constants are done at once, and the multiplications by 0 and 1 and additions of 0 that a
robot's geometry makes (joint axes along z, DH rotations by 90 degrees, zero offsets) are
dropped, so the tape holds only what this robot needs. An operation already on the tape is
reused (common subexpressions, by their operands). The generated kernels of
:mod:`kinedyn.dynamics._generated` are written on it.

The folding assumes finite values (``0 * x`` is taken as 0): the generated kernels check
their inputs first, as the layer's kernels do.
"""
from __future__ import annotations

import re

__all__ = ["Tape", "Var", "snap"]

_NAME = re.compile(r"\b[A-Za-z_]\w*\b")


def snap(x: float, tol: float = 1e-15) -> float:
    """``x`` with rounding residue at 0 and +-1 removed (``cos(pi/2)`` is 6e-17): for unit
    quantities (rotation entries, axes) only, so that the tape sees their zeros."""
    x = float(x)
    for c in (0.0, 1.0, -1.0):
        if abs(x - c) <= tol:
            return c
    return x


class Var:
    """A value on a :class:`Tape`: the name of the line that computes it."""

    __slots__ = ("tape", "name", "neg")

    def __init__(self, tape: "Tape", name: str, neg: "Var | None" = None):
        self.tape = tape
        self.name = name
        self.neg = neg  # the Var this one is the negation of

    def __add__(self, o):
        return add(self, o)

    __radd__ = __add__

    def __sub__(self, o):
        return sub(self, o)

    def __rsub__(self, o):
        return sub(o, self)

    def __mul__(self, o):
        return mul(self, o)

    __rmul__ = __mul__

    def __truediv__(self, o):
        return div(self, o)

    def __neg__(self):
        return neg(self)

    def __repr__(self):
        return self.name


def _c(x) -> bool:
    return not isinstance(x, Var)


def _code(x) -> str:
    if isinstance(x, Var):
        return x.name
    x = float(x)
    return repr(x) if x >= 0.0 else f"({x!r})"


def _tape(a, b):
    return a.tape if isinstance(a, Var) else b.tape


def add(a, b):
    if _c(a) and _c(b):
        return float(a) + float(b)
    if _c(a) and a == 0.0:
        return b
    if _c(b) and b == 0.0:
        return a
    if isinstance(b, Var) and b.neg is not None:
        return sub(a, b.neg)
    if isinstance(a, Var) and a.neg is not None:
        return sub(b, a.neg)
    return _tape(a, b).op("+", a, b, commutes=True)


def sub(a, b):
    if _c(a) and _c(b):
        return float(a) - float(b)
    if _c(b) and b == 0.0:
        return a
    if _c(a) and a == 0.0:
        return neg(b)
    if a is b:
        return 0.0
    if isinstance(b, Var) and b.neg is not None:
        return add(a, b.neg)
    return _tape(a, b).op("-", a, b)


def mul(a, b):
    if _c(a) and _c(b):
        return float(a) * float(b)
    if _c(b):
        a, b = b, a
    if _c(a):
        if a == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if a == -1.0:
            return neg(b)
    return _tape(a, b).op("*", a, b, commutes=True)


def div(a, b):
    if _c(a) and _c(b):
        return float(a) / float(b)
    if _c(a) and a == 0.0:
        return 0.0
    if _c(b) and b == 1.0:
        return a
    return _tape(a, b).op("/", a, b)


def neg(a):
    if _c(a):
        return -float(a)
    if a.neg is not None:
        return a.neg
    v = a.tape.line(f"-{a.name}", ("neg", a.name))
    v.neg = a
    return v


def dot(xs, ys):
    """``sum_k xs[k] ys[k]``, adding only the non-zero products."""
    acc = 0.0
    for x, y in zip(xs, ys):
        acc = add(acc, mul(x, y))
    return acc


class Tape:
    """Straight-line code under construction: :meth:`line` and :meth:`op` append to
    :attr:`lines` (without indentation) and return the :class:`Var` of the result."""

    def __init__(self, prefix: str = "t"):
        self.lines: list[str] = []
        self._defines: list[str | None] = []  # the name each line assigns (None: a check)
        self._memo: dict = {}
        self._prefix = prefix

    def line(self, code: str, key=None, name: str | None = None) -> Var:
        """``name = code`` (a fresh name unless given); ``key`` reuses an earlier line."""
        if key is not None and key in self._memo:
            return self._memo[key]
        v = Var(self, name or f"{self._prefix}{len(self.lines)}")
        self.lines.append(f"{v.name} = {code}")
        self._defines.append(v.name)
        if key is not None:
            self._memo[key] = v
        return v

    def op(self, o: str, a, b, commutes: bool = False) -> Var:
        ka, kb = _code(a), _code(b)
        if commutes and kb < ka:
            ka, kb = kb, ka
        return self.line(f"{ka} {o} {kb}", (o, ka, kb))

    def call(self, fn: str, a) -> Var:
        """``fn(a)`` (``cos``, ``sin``: names the generated module imports)."""
        if _c(a):
            raise ValueError(f"{fn} of a constant belongs to the generator, not the tape")
        return self.line(f"{fn}({a.name})", (fn, a.name))

    def input(self, code: str) -> Var:
        """An input read once (``q[3]``)."""
        return self.line(code, ("in", code))

    def check(self, code: str) -> None:
        """A line kept whatever is used (``if not D > 0.0: return 3``)."""
        self.lines.append(code)
        self._defines.append(None)

    def live(self, roots: list[str]) -> list[str]:
        """The lines that the checks and the code ``roots`` (the outputs) need, in order:
        the rest of the tape (the entries of an inertia no output reads) is dropped."""
        need = set()
        for code in roots:
            need.update(_NAME.findall(code))
        keep = [False] * len(self.lines)
        for k in range(len(self.lines) - 1, -1, -1):
            name = self._defines[k]
            if name is None or name in need:
                keep[k] = True
                rhs = self.lines[k] if name is None else self.lines[k].split(" = ", 1)[1]
                need.update(_NAME.findall(rhs))
        return [line for line, k in zip(self.lines, keep) if k]

    @property
    def ops(self) -> int:
        """Arithmetic lines on the tape (reads, ``cos`` and ``sin`` included)."""
        return len(self.lines)
