"""Common-subexpression form of a derivation: :class:`CSEForm`.

For chains of more than three joints the expanded entries of ``M``, ``C`` and ``g`` are
big (Panda: 611k sympy operations in C), while the same functions written as a list of
subexpressions ``x_0, x_1, ...`` stay small (Panda: about 40k operations). The form is built
from the engine's normal-form polynomials with the same symengine elimination as the
generated code (:func:`kinedyn.symbolic._codegen.cse`), jointly over the chosen matrices
(so they share subexpressions). For ``n >= STRUCTURED_C_MIN_N`` C is written as the
Christoffel sums over the derivatives ``∂M_jk/∂q_l``
(:func:`kinedyn.symbolic._codegen.christoffel_sums`, each derivative one subexpression),
which is both smaller and far faster to eliminate than its expansion (Panda: 2 s against
18 s).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import sympy as sp

from kinedyn.errors import ModelError
from kinedyn.symbolic import _codegen
from kinedyn.symbolic._convert import Converter

__all__ = ["CSEForm", "build_cse", "normalize_which", "MATRICES"]

MATRICES = ("M", "C", "g")


@dataclass(eq=False)
class CSEForm:
    """M, C and g as shared subexpressions: evaluate ``replacements`` in order, then the
    matrices.

    Attributes:
        which: the matrices included (a subset of ``("M", "C", "g")``, in that order).
        replacements: ``[(x_k, expr), ...]``; ``expr`` is in the joint symbols, the
            parameters and the earlier ``x_i``.
        M: ``(n, n)`` (symmetric), C: ``(n, n)``, g: ``(n, 1)`` sympy matrices in the
            ``x_k`` (None for a matrix not in ``which``).
        seconds: time spent building the form [s].
    """

    which: tuple
    replacements: list
    M: sp.ImmutableMatrix | None
    C: sp.ImmutableMatrix | None
    g: sp.ImmutableMatrix | None
    seconds: float
    _ops: int | None = field(default=None, repr=False)

    @property
    def symbols(self) -> list:
        """The subexpression symbols ``x_0, x_1, ...`` in evaluation order."""
        return [x for x, _ in self.replacements]

    def matrices(self) -> dict:
        """``{"M": ..., "C": ..., "g": ...}`` for the matrices in :attr:`which`."""
        return {k: getattr(self, k) for k in self.which}

    def count_ops(self) -> int:
        """sympy ``count_ops`` of the whole form (replacements and matrices)."""
        if self._ops is None:
            total = sum(sp.count_ops(e) for _, e in self.replacements)
            for A in self.matrices().values():
                total += sum(sp.count_ops(x) for x in A)
            self._ops = int(total)
        return self._ops

    def substitute(self, expr):
        """``expr`` (an expression or matrix in the ``x_k``) with every ``x_k`` replaced by
        its definition, recursively: the original expression in the joint symbols."""
        # Innermost first: each replacement only refers to earlier ones.
        full: dict = {}
        for x, e in self.replacements:
            full[x] = e.xreplace(full)
        return expr.xreplace(full)

    def __repr__(self) -> str:
        return (f"CSEForm(which={self.which}, replacements={len(self.replacements)}, "
                f"seconds={self.seconds:.3g})")


def normalize_which(which) -> tuple:
    """``which`` as a tuple in the order M, C, g; ModelError for anything else."""
    if isinstance(which, str):
        which = (which,)
    try:
        items = list(which)
    except TypeError:
        raise ModelError(f"cse: which must be a sequence of {MATRICES}, given {which!r}",
                         "which", which) from None
    bad = [w for w in items if w not in MATRICES]
    if bad:
        raise ModelError(f"cse: unknown matrix {bad[0]!r} in which (expected a subset of "
                         f"{MATRICES})", "which", which)
    if not items:
        raise ModelError(f"cse: which is empty (expected a subset of {MATRICES})",
                         "which", which)
    if len(set(items)) != len(items):
        raise ModelError(f"cse: which names a matrix twice: {tuple(items)}", "which", which)
    return tuple(w for w in MATRICES if w in items)


def _prefix(taken: set) -> str:
    """A name for the subexpression symbols that no parameter uses."""
    for p in ("x", "xi", "w", "z", "u"):
        if not any(t == p or t.startswith(p + "_") for t in taken):
            return p
    k = 0
    while any(t.startswith(f"x{k}_") for t in taken):
        k += 1
    return f"x{k}"


def build_cse(dyn, which: tuple) -> CSEForm:
    """The :class:`CSEForm` of ``dyn`` for the (normalized) matrices ``which``."""
    t0 = time.perf_counter()
    ch, n = dyn._chain, dyn.n
    structured = "C" in which and n >= _codegen.STRUCTURED_C_MIN_N
    blocks = {}
    if "M" in which:
        blocks["M"] = [ch.M[j][k] for j in range(n) for k in range(j, n)]
    if "C" in which:
        if structured:
            keys, dexprs, sums = _codegen.christoffel_sums(n, ch.dM)
            blocks["C"] = dexprs
        else:
            blocks["C"] = [x for row in ch.C for x in row]
    if "g" in which:
        blocks["g"] = list(ch.g)

    prefix = _prefix({str(p) for p in dyn.parameters})
    count = 0

    def new_symbol():
        nonlocal count
        x = sp.Symbol(f"{prefix}_{count}")
        count += 1
        return x

    # One elimination over all the chosen matrices: for the Panda 4% fewer operations and
    # 11% less LaTeX than one per matrix (as the generated kernels do), for 0.7 s more.
    # symengine -> sympy with the derivation's fast converter (the replacements are
    # polynomials in its atoms), the cse symbols renamed x_0, x_1, ... in order.
    flat = [e for exprs in blocks.values() for e in exprs]
    repl, reduced, _ = _codegen.cse(flat)
    names = {x: new_symbol() for x, _ in repl}
    slow_names = {x._sympy_(): y for x, y in names.items()}
    convert = Converter({**dyn._convert.bases, **names}, {**dyn._convert.fallback, **slow_names})
    out = [(names[x], convert(e)) for x, e in repl]
    red, it = {}, iter(reduced)
    for name, exprs in blocks.items():
        red[name] = [convert(next(it)) for _ in exprs]

    M = C = g = None
    if "M" in which:
        upper, it = {}, iter(red["M"])
        for j in range(n):
            for k in range(j, n):
                upper[(j, k)] = next(it)
        M = sp.ImmutableMatrix(n, n, lambda j, k: upper[(min(j, k), max(j, k))])
    if "C" in which:
        if structured:
            # Each derivative of M becomes a named subexpression (unless it already is a
            # symbol or a number), so C reads as Christoffel sums of a few symbols.
            d = {}
            for key, e in zip(keys, red["C"]):
                if e.is_Symbol or e.is_number:
                    d[key] = e
                else:
                    sym = new_symbol()
                    out.append((sym, e))
                    d[key] = sym
            entries = {}
            for (k, j), terms in sums:
                by_rate: dict = {}
                for coef, key, i in terms:
                    by_rate.setdefault(i, []).append(d[key] if coef > 0 else -d[key])
                rates = [sp.Add(*xs) * dyn.qd[i] for i, xs in by_rate.items()]
                entries[(k, j)] = sp.Add(*rates) / 2
            C = sp.ImmutableMatrix(n, n, lambda k, j: entries[(k, j)])
        else:
            C = sp.ImmutableMatrix(n, n, red["C"])
    if "g" in which:
        g = sp.ImmutableMatrix(n, 1, red["g"])
    return CSEForm(which, out, M, C, g, time.perf_counter() - t0)
