"""Evaluating a derivation: :class:`NumericDynamics`, generated from the closed forms."""
from __future__ import annotations

from typing import Mapping

import numpy as np
import symengine as se

from kinedyn._validate import batch_pair, joint_array, not_finite
from kinedyn.errors import ModelError
from kinedyn.symbolic import _codegen

__all__ = ["NumericDynamics", "build_numeric"]

BACKENDS = ("auto", "numba", "numpy")


class NumericDynamics:
    """M, C and g of a :class:`~kinedyn.symbolic.SymbolicDynamics`, as generated code.

    Each method takes ``(..., n)`` arrays (leading batch dimensions broadcast) and returns
    ``(..., n, n)`` or ``(..., n)``, like :func:`kinedyn.mass_matrix` and friends.

    Attributes:
        n: number of joints. backend: ``"numba"`` or ``"numpy"``.
        ops: number of operations of the generated expressions (after cse).
        source: the generated Python source.
    """

    def __init__(self, name: str, n: int, module, backend: str, ops: int, source: str):
        self.name, self.n, self.backend, self.ops, self.source = name, n, backend, ops, source
        self._m = module
        self._numba = backend == "numba"
        self._shape = (n,)

    def __repr__(self) -> str:
        return f"NumericDynamics({self.name!r}, n={self.n}, backend={self.backend!r}, " \
               f"ops={self.ops})"

    def _q(self, q, name):
        q = joint_array(q, self.n, name)
        if not self._numba and not np.all(np.isfinite(q)):
            raise not_finite(name, q)
        return q

    def _run(self, one, many, args, names, out_tail):
        if not self._numba:
            out = np.empty(args[0].shape[:-1] + out_tail)
            one(*args, out)
            return out
        batch = args[0].shape[:-1]
        if not batch:
            out = np.empty(out_tail)
            if one(*args, out):
                return out
        else:
            flat = [a.reshape(-1, self.n) for a in args]
            out = np.empty((flat[0].shape[0],) + out_tail)
            ok = np.empty(flat[0].shape[0], dtype=np.bool_)
            many(*flat, out, ok)
            if ok.all():
                return out.reshape(batch + out_tail)
        for a, nm in zip(args, names):
            if not np.all(np.isfinite(a)):
                raise not_finite(nm, a)
        raise AssertionError("non-finite input not found")  # pragma: no cover

    def mass_matrix(self, q) -> np.ndarray:
        """``M(q)`` ``(..., n, n)`` for ``q`` ``(..., n)`` [rad or m]."""
        if self._numba and type(q) is np.ndarray and q.shape == self._shape \
                and q.dtype == np.float64:
            out = np.empty((self.n, self.n))
            if self._m.M_one(q, out):
                return out
        q = self._q(q, "q")
        return self._run(self._m.M_one, getattr(self._m, "M_many", None), (q,), ("q",),
                         (self.n, self.n))

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Christoffel ``C(q, q̇)`` ``(..., n, n)``; ``q, qd`` ``(..., n)`` broadcast."""
        if self._numba and type(q) is np.ndarray and type(qd) is np.ndarray \
                and q.shape == self._shape and qd.shape == self._shape \
                and q.dtype == np.float64 and qd.dtype == np.float64:
            out = np.empty((self.n, self.n))
            if self._m.C_one(q, qd, out):
                return out
        q, qd = self._q(q, "q"), self._q(qd, "qd")
        q, qd = batch_pair(q, qd, ("q", "qd"))
        return self._run(self._m.C_one, getattr(self._m, "C_many", None), (q, qd),
                         ("q", "qd"), (self.n, self.n))

    def gravity_vector(self, q) -> np.ndarray:
        """``g(q)`` ``(..., n)``."""
        if self._numba and type(q) is np.ndarray and q.shape == self._shape \
                and q.dtype == np.float64:
            out = np.empty(self.n)
            if self._m.g_one(q, out):
                return out
        q = self._q(q, "q")
        return self._run(self._m.g_one, getattr(self._m, "g_many", None), (q,), ("q",),
                         (self.n,))


def _values(dyn, values: Mapping | None) -> dict:
    """symengine substitutions for the parameter symbols; ModelError names what is missing."""
    params = list(dyn.parameters)
    if not params:
        if values:
            raise ModelError(f"to_numeric: {dyn.robot_name} has no parameter symbols, "
                             f"given values for {sorted(map(str, values))}", "values", values)
        return {}
    values = dict(values or {})
    by_name = {str(k): v for k, v in values.items()}
    known = {str(p) for p in params}
    unknown = sorted(set(by_name) - known)
    if unknown:
        raise ModelError(f"to_numeric: unknown parameter symbols {unknown} "
                         f"(the model's: {sorted(known)})", unknown[0], unknown)
    missing = sorted(known - set(by_name))
    if missing:
        raise ModelError(f"to_numeric: no value for the parameter symbols {missing}",
                         missing[0], missing)
    subs = {}
    for p in params:
        v = by_name[str(p)]
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise ModelError(f"to_numeric: value of {p} is not a number: {v!r}", str(p),
                             v) from None
        if not np.isfinite(v):
            raise ModelError(f"to_numeric: value of {p} is not finite: {v}", str(p), v)
        subs[se.Symbol(str(p))] = se.RealDouble(v)
    return subs


def build_numeric(dyn, values: Mapping | None, backend: str) -> NumericDynamics:
    if backend not in BACKENDS:
        raise ModelError(f"to_numeric: unknown backend {backend!r} (expected one of "
                         f"{', '.join(BACKENDS)})", "backend", backend)
    ch, n = dyn._chain, dyn.n
    subs = _values(dyn, values)
    sub = (lambda e: se.expand(e.subs(subs))) if subs else (lambda e: e)  # noqa: E731
    M = [[sub(x) for x in row] for row in ch.M]
    g = [sub(x) for x in ch.g]
    if n >= _codegen.STRUCTURED_C_MIN_N:
        C = None
        dM = [[[sub(x) for x in row] for row in D] for D in ch.dM]
    else:
        C = [[sub(x) for x in row] for row in ch.C]
        dM = None
    blocks = _codegen.plan(n, M, C, g, dM)
    if backend == "auto":
        ops = sum(b[-1] for b in blocks.values())
        backend = "numba" if ops <= _codegen.NUMBA_OPS_LIMIT else "numpy"
    source, ops = _codegen.generate(n, ch.revolute, ch.s, ch.c, ch.q, ch.qd, blocks, backend)
    module = _codegen.load_source(source, persist=backend == "numba")
    return NumericDynamics(dyn.robot_name, n, module, backend, ops, source)

