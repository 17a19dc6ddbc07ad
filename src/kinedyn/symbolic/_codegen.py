"""Code generation: M, C and g of a derivation as numba (or numpy) source.

The normal-form polynomials of :mod:`kinedyn.symbolic._engine` go through symengine's
common-subexpression elimination, then a small printer writes straight-line Python: one
kernel per quantity for one configuration (for numba, with the kernel layer's signature, so
that its batched twin and its call path are the library's own). The
source is written to a cache directory keyed by its hash, so numba's on-disk cache works
and a second process does not compile again.
"""
from __future__ import annotations

import hashlib
import types

import symengine as se

from kinedyn._cache import load_module
from kinedyn.errors import ModelError

__all__ = ["generate", "load_source", "plan", "christoffel_sums", "cse", "NUMBA_OPS_LIMIT"]

# Above this many operations (after cse) numba's compile time (tens of seconds) outweighs
# its speed for the interactive use a symbolic model gets, so "auto" picks numpy.
NUMBA_OPS_LIMIT = 6000


def _join(parts: list, op: str, width: int = 32) -> str:
    """``parts`` joined by ``op`` as a balanced tree: Python's parser recurses once per
    operand of a flat chain, and the sums of a 7-DoF arm have thousands of terms."""
    while len(parts) > width:
        parts = ["(" + op.join(parts[i:i + width]) + ")" for i in range(0, len(parts), width)]
    return "(" + op.join(parts) + ")"


class _Printer:
    """Python source of symengine expressions; floats printed with ``repr`` (round-trip)."""

    def __init__(self, names: dict):
        self.names = names

    def __call__(self, e) -> str:
        names = self.names
        if e in names:
            return names[e]
        if e.is_Integer:
            return f"{int(e)}.0"
        if e.is_number:
            v = complex(e)
            if v.imag != 0.0:
                raise ModelError(f"complex constant {e} in a generated expression", None, e)
            return repr(float(v.real))
        if e.is_Symbol:
            raise ModelError(f"symbol {e} has no value (pass it to to_numeric(values=...))",
                             str(e), e)
        if e.is_Add:
            return _join([self(a) for a in e.args], " + ")
        if e.is_Mul:
            args = list(e.args)
            if args[0].is_number and float(args[0]) == -1.0:
                return "(-" + _join([self(a) for a in args[1:]], "*") + ")"
            return _join([self(a) for a in args], "*")
        if e.is_Pow:
            b, x = e.args
            if x.is_Integer:
                k = int(x)
                if k == 2:
                    sb = self(b)
                    return f"({sb}*{sb})"
                if k == -1:
                    return f"(1.0/{self(b)})"
                return f"({self(b)}**{k})"
            return f"({self(b)}**{self(x)})"
        fname = type(e).__name__
        if fname in ("sin", "cos", "tan", "exp", "log", "sqrt", "atan2"):
            return f"{fname}(" + ", ".join(self(a) for a in e.args) + ")"
        raise ModelError(f"cannot generate code for {e!r} ({fname})", None, e)


def cse(exprs: list) -> tuple[list, list, int]:
    """symengine's common-subexpression elimination of ``exprs``: ``(replacements,
    reduced, ops)``, ``ops`` the operations of both (symengine ``count_ops``)."""
    repl, reduced = se.cse(exprs)
    ops = sum(se.count_ops(v) for _, v in repl) + sum(se.count_ops(e) for e in reduced)
    return repl, reduced, ops


# Above this many joints C is generated from the derivatives of M (Christoffel sums at run
# time): its expanded entries are several times bigger and slow to cse (Panda: 95k
# operations and 15 s, against 35k and 1 s).
STRUCTURED_C_MIN_N = 4


def christoffel_sums(n: int, dM: list) -> tuple[list, list, list]:
    """C as sums over the derivatives of M: ``C_kj = Σ_i ½ (d_ikj + d_jki - d_kij) q̇_i``
    with ``d_ljk = ∂M_jk/∂q_l``.

    Returns ``keys`` (the ``(l, j, k)``, ``j <= k``, of the nonzero derivatives), their
    expressions ``exprs``, and ``sums``: per entry, row-major, ``((k, j), [(coef, key, i),
    ...])`` with ``coef`` ±0.5.
    """
    keys, exprs = [], []
    for l in range(n):
        for j in range(n):
            for k in range(j, n):
                if dM[l][j][k] != 0:
                    keys.append((l, j, k))
                    exprs.append(dM[l][j][k])
    known = set(keys)

    def d(l, j, k):
        key = (l, min(j, k), max(j, k))
        return key if key in known else None

    sums = []
    for k in range(n):
        for j in range(n):
            terms = []
            for i in range(n):
                for coef, key in ((0.5, d(i, k, j)), (0.5, d(j, k, i)), (-0.5, d(k, i, j))):
                    if key is not None:
                        terms.append((coef, key, i))
            sums.append(((k, j), terms))
    return keys, exprs, sums


def plan(n: int, M: list, C: list, g: list, dM: list) -> dict:
    """The cse'd blocks of the three kernels, independent of the backend.

    Each block is ``(repl, targets, reduced, post, ops)``; a target is ``("out", j, k)``,
    ``("out", j)`` or a local name; ``post`` are ``(target, [(coef, local, rate), ...])`` sums
    assembled after the block (the structured C).
    """
    blocks = {}
    m_t = [("out", j, k) for j in range(n) for k in range(j, n)]
    repl, red, ops = cse([M[j][k] for j in range(n) for k in range(j, n)])
    blocks["M"] = (repl, m_t, red, [], ops)
    if n >= STRUCTURED_C_MIN_N:
        keys, exprs, sums = christoffel_sums(n, dM)
        repl, red, ops = cse(exprs)
        names = {key: "d{}_{}_{}".format(*key) for key in keys}
        post = []
        for (k, j), terms in sums:
            post.append((("out", k, j), [(coef, names[key], i) for coef, key, i in terms]))
            ops += 2 * len(terms)
        blocks["C"] = (repl, list(names.values()), red, post, ops)
    else:
        repl, red, ops = cse([x for row in C for x in row])
        blocks["C"] = (repl, [("out", j, k) for j in range(n) for k in range(n)], red, [], ops)
    repl, red, ops = cse(list(g))
    blocks["g"] = (repl, [("out", j) for j in range(n)], red, [], ops)
    return blocks


def generate(n: int, revolute: list, s: list, c: list, q: list, qd: list, blocks: dict,
             backend: str, params: tuple = ()) -> tuple[str, int]:
    """Source of a module with kernels ``M``, ``C``, ``g``.

    numba: kernels of the layer's signature (:mod:`kinedyn.kernels`),
    ``M(J, G, q, flags, out, ws) -> status`` and ``C(J, G, q, qd, flags, out, ws)`` (the
    workspace ``ws`` unused), whose batched
    twins and public call path are :mod:`kinedyn._call`'s; the free parameter symbols
    ``params`` are read from ``G`` ``(k,)`` in this order (``J`` is unused). numpy:
    vectorised ``M(q, p, out)``, ``C(q, qd, p, out)``, ``g(q, p, out)`` over leading
    dimensions, ``p`` ``(..., k)``.

    Returns the source and the number of operations of the generated expressions.
    """
    numpy = backend == "numpy"
    names = {}
    head_q, head_qd, head_p = [], [], []
    for k, sym in enumerate(params):
        names[sym] = f"p{k}"
        head_p.append(f"    p{k} = " + (f"p[..., {k}]" if numpy else f"G[{k}]"))
    for i in range(n):
        src = f"q[..., {i}]" if numpy else f"q[{i}]"
        if revolute[i]:
            names[s[i]] = f"s{i}"
            names[c[i]] = f"c{i}"
            head_q.append(f"    s{i} = sin({src})")
            head_q.append(f"    c{i} = cos({src})")
        names[q[i]] = f"q{i}"
        head_q.append(f"    q{i} = {src}")
        names[qd[i]] = f"qd{i}"
        head_qd.append(f"    qd{i} = " + (f"qd[..., {i}]" if numpy else f"qd[{i}]"))

    def target(t):
        if isinstance(t, str):
            return t
        idx = ", ".join(str(i) for i in t[1:])
        return f"out[..., {idx}]" if numpy else f"out[{idx}]"

    lines = ["# generated by kinedyn.symbolic; do not edit", "from math import pi"]
    if numpy:
        lines += ["from numpy import sin, cos, tan, exp, log, sqrt, arctan2 as atan2", ""]
    else:
        lines += ["from math import sin, cos, tan, exp, log, sqrt, atan2, isfinite",
                  "from kinedyn.kernels._jit import kernel", ""]
    total = 0

    def kernel(name, args, head, mirror):
        nonlocal total
        repl, targets, reduced, post, ops = blocks[name]
        total += ops
        local = dict(names)
        pr = _Printer(local)
        if numpy:
            lines.append(f"def {name}({', '.join(args + ['p'])}, out):")
        else:
            lines.append("@kernel(fastmath=False)")
            lines.append(f"def {name}(J, G, {', '.join(args)}, flags, out, ws):")
            for a in args:
                lines.append(f"    for v in {a}:")
                lines.append("        if not isfinite(v):")
                lines.append("            return -1")
        lines.extend(head)
        for k, (sym, val) in enumerate(repl):
            lines.append(f"    t{k} = {pr(val)}")
            local[sym] = f"t{k}"
        for t, e in zip(targets, reduced):
            lines.append(f"    {target(t)} = {pr(e)}")
        for t, terms in post:
            rhs = " + ".join(f"({coef!r})*{nm}*qd{i}" for coef, nm, i in terms) or "0.0"
            lines.append(f"    {target(t)} = {rhs}")
        for dst, src in mirror:
            lines.append(f"    {target(dst)} = {target(src)}")
        lines.append("    return 0" if not numpy else "    return True")
        lines.append("")

    mirror = [(("out", k, j), ("out", j, k)) for j in range(n) for k in range(j + 1, n)]
    kernel("M", ["q"], head_q + head_p, mirror)
    kernel("C", ["q", "qd"], head_q + head_qd + head_p, [])
    kernel("g", ["q"], head_q + head_p, [])
    return "\n".join(lines) + "\n", total


def load_source(source: str, persist: bool = True):
    """Import ``source`` as a module, from a file named by its hash when ``persist`` (numba's
    on-disk cache needs a file; numpy code is compiled in memory)."""
    if persist:
        return load_module(source, "symbolic", "kinedyn_sym")
    digest = hashlib.sha256(source.encode()).hexdigest()[:20]
    module = types.ModuleType(f"kinedyn_sym_{digest}")
    exec(compile(source, f"<{module.__name__}>", "exec"), module.__dict__)  # noqa: S102 - our own code
    return module
