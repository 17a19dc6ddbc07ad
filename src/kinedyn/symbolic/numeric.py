"""Evaluating a derivation: :class:`NumericDynamics`, generated from the closed forms.

A derivation in parameter symbols either gets numbers for them (``to_numeric(values)``,
baked into the code) or keeps them free (``to_numeric()``): :class:`ParametricDynamics`
then reads them at each call, as keyword arguments.
"""
from __future__ import annotations

import types
from typing import Mapping

import numpy as np
import symengine as se

from kinedyn._call import general, numeric
from kinedyn._validate import joint_array, not_finite
from kinedyn.compiled import Packed
from kinedyn.errors import ArgumentError, ModelError, ShapeError
from kinedyn.symbolic import _codegen

__all__ = ["NumericDynamics", "ParametricDynamics", "build_numeric"]

BACKENDS = ("auto", "numba", "numpy")


def _stub_q(self, q, *, out=None):
    pass


def _stub_q_qd(self, q, qd, *, out=None):
    pass


class NumericDynamics:
    """M, C and g of a :class:`~kinedyn.symbolic.SymbolicDynamics`, as generated code.

    Each method takes ``(..., n)`` arrays (leading batch dimensions broadcast) and returns
    ``(..., n, n)`` or ``(..., n)``, like :func:`kinedyn.mass_matrix` and friends, with
    ``out=``; the numba backend runs on the library's one call path
    (:mod:`kinedyn._call`: the same checks, fast path and threaded batches).

    Attributes:
        n: number of joints. backend: ``"numba"`` or ``"numpy"``.
        ops: number of operations of the generated expressions (after cse).
        source: the generated Python source.
        parameters: names of the parameters each call takes (empty: all fixed).
    """

    parameters: tuple = ()

    def __init__(self, name: str, n: int, module, backend: str, ops: int, source: str):
        self.name, self.n, self.backend, self.ops, self.source = name, n, backend, ops, source
        self._m = module
        self._numba = backend == "numba"
        # The packed arrays the call path hands to the kernels: no joint data (the closed
        # forms carry it), the parameter values in G (none when all are fixed).
        self._memo = {"packed": Packed(n, np.zeros((n, 0)), np.zeros(0))}
        self._specs = {}
        if self._numba:
            for key, attr, stub, shape in (("M", "mass_matrix", _stub_q, (n, n)),
                                           ("C", "coriolis_matrix", _stub_q_qd, (n, n)),
                                           ("g", "gravity_vector", _stub_q, (n,))):
                fn = numeric(getattr(module, key), repr(shape))(stub)
                setattr(self, f"_{attr}", types.MethodType(fn, self))
                self._specs[key] = fn.__wrapped_spec__

    def __repr__(self) -> str:
        return f"NumericDynamics({self.name!r}, n={self.n}, backend={self.backend!r}, " \
               f"ops={self.ops})"

    def _numpy(self, fn, xs, names, tail, P, out):
        """The numpy backend: vectorised over the broadcast batch."""
        xs = [joint_array(x, self.n, nm) for x, nm in zip(xs, names)]
        for x, nm in zip(xs, names):
            if not np.all(np.isfinite(x)):
                raise not_finite(nm, x)
        shape = xs[0].shape[:-1]
        try:
            shape = np.broadcast_shapes(*(x.shape[:-1] for x in xs), P.shape[:-1])
        except ValueError:
            raise ShapeError(names[-1], f"broadcastable with {names[0]} {xs[0].shape}",
                             xs[-1].shape, "batch dimensions do not broadcast") from None
        xs = [np.broadcast_to(x, shape + x.shape[-1:]) for x in xs]
        res = np.empty(shape + tail) if out is None else out
        if res.shape != shape + tail:
            raise ShapeError("out", f"{shape + tail}", res.shape)
        fn(*xs, np.broadcast_to(P, shape + P.shape[-1:]), res)
        return res

    def mass_matrix(self, q, *, out=None) -> np.ndarray:
        """``M(q)`` ``(..., n, n)`` for ``q`` ``(..., n)`` [rad or m]."""
        if self._numba:
            return self._mass_matrix(q, out=out)
        return self._numpy(self._m.M, (q,), ("q",), (self.n, self.n), np.zeros(0), out)

    def coriolis_matrix(self, q, qd, *, out=None) -> np.ndarray:
        """Christoffel ``C(q, q̇)`` ``(..., n, n)``; ``q, qd`` ``(..., n)`` broadcast."""
        if self._numba:
            return self._coriolis_matrix(q, qd, out=out)
        return self._numpy(self._m.C, (q, qd), ("q", "qd"), (self.n, self.n), np.zeros(0),
                           out)

    def gravity_vector(self, q, *, out=None) -> np.ndarray:
        """``g(q)`` ``(..., n)``."""
        if self._numba:
            return self._gravity_vector(q, out=out)
        return self._numpy(self._m.g, (q,), ("q",), (self.n,), np.zeros(0), out)


class ParametricDynamics(NumericDynamics):
    """M, C and g of a derivation in parameter symbols, the parameters given at each call.

    Each method takes the joint arrays as :class:`NumericDynamics` does and every name of
    :attr:`parameters` as a keyword argument: a number, or an array that broadcasts with the
    batch dimensions (a batch of robots).

    >>> import kinedyn as kd
    >>> dyn = kd.symbolic.derive(kd.models.planar2r(symbolic=True))
    >>> fast = dyn.to_numeric(backend="numpy")
    >>> fast.parameters
    ('I1', 'I2', 'g0', 'l1', 'l2', 'lc1', 'lc2', 'm1', 'm2')
    >>> fast.gravity_vector([0.0, 0.0], l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, m1=1.0, m2=1.0,
    ...                     I1=0.1, I2=0.1, g0=10.0)
    array([20.,  5.])
    """

    def __init__(self, name: str, n: int, module, backend: str, ops: int, source: str,
                 parameters: tuple):
        super().__init__(name, n, module, backend, ops, source)
        self.parameters = tuple(parameters)

    def __repr__(self) -> str:
        return super().__repr__()[:-1] + f", parameters={list(self.parameters)})"

    def _p(self, params: dict) -> np.ndarray:
        """The parameter values as one ``(..., k)`` array, in :attr:`parameters` order."""
        unknown = sorted(set(params) - set(self.parameters))
        if unknown:
            raise ArgumentError(unknown[0], params[unknown[0]],
                                f"unknown parameter of {self.name} (its parameters: "
                                f"{', '.join(self.parameters)})")
        missing = [p for p in self.parameters if p not in params]
        if missing:
            raise ArgumentError(missing[0], None, f"{self.name} needs the parameters "
                                f"{', '.join(self.parameters)} as keyword arguments; "
                                f"missing {', '.join(missing)}")
        vals = []
        for name in self.parameters:
            v = params[name]
            try:
                v = np.asarray(v, dtype=np.float64)
            except (TypeError, ValueError):
                raise ArgumentError(name, v, f"expected a number or an array of numbers, "
                                    f"given {v!r:.80}") from None
            if not np.all(np.isfinite(v)):
                raise not_finite(name, v)
            vals.append(v)
        try:
            shape = np.broadcast_shapes(*(v.shape for v in vals))
        except ValueError:
            raise ShapeError("parameters", "shapes that broadcast together",
                             {p: v.shape for p, v in zip(self.parameters, vals)}) from None
        P = np.empty(shape + (len(vals),))
        for k, v in enumerate(vals):
            P[..., k] = v
        return P

    def _call(self, which: str, xs, names, params, tail, out):
        P = self._p(params)
        if not self._numba:
            return self._numpy(getattr(self._m, which), xs, names, tail, P, out)
        spec = self._specs[which]
        if P.ndim == 1:  # one robot: the parameters are the kernel's G
            c = Packed(self.n, np.zeros((self.n, 0)), P)
            return general(spec, None, c, xs, 0, out)
        # A batch of robots: each distinct parameter row on its own slice of the batch.
        xs = [joint_array(x, self.n, nm) for x, nm in zip(xs, names)]
        try:
            shape = np.broadcast_shapes(*(x.shape[:-1] for x in xs), P.shape[:-1])
        except ValueError:
            raise ShapeError("parameters", f"broadcastable with {names[0]} "
                             f"{xs[0].shape}", P.shape[:-1]) from None
        xs = [np.broadcast_to(x, shape + x.shape[-1:]).reshape(-1, self.n) for x in xs]
        Pf = np.broadcast_to(P, shape + P.shape[-1:]).reshape(-1, P.shape[-1])
        res = np.empty((Pf.shape[0],) + tail)
        rows, inverse = np.unique(Pf, axis=0, return_inverse=True)
        for r, prow in enumerate(rows):
            sel = np.flatnonzero(inverse.ravel() == r)
            c = Packed(self.n, np.zeros((self.n, 0)), np.ascontiguousarray(prow))
            res[sel] = general(spec, None, c, [x[sel] for x in xs], 0, None)
        res = res.reshape(shape + tail)
        if out is not None:
            out[...] = res
            return out
        return res

    def mass_matrix(self, q, *, out=None, **params) -> np.ndarray:
        """``M(q)`` ``(..., n, n)`` for ``q`` ``(..., n)`` [rad or m] and the parameters."""
        return self._call("M", (q,), ("q",), params, (self.n, self.n), out)

    def coriolis_matrix(self, q, qd, *, out=None, **params) -> np.ndarray:
        """Christoffel ``C(q, q̇)`` ``(..., n, n)``; ``q, qd`` ``(..., n)`` broadcast."""
        return self._call("C", (q, qd), ("q", "qd"), params, (self.n, self.n), out)

    def gravity_vector(self, q, *, out=None, **params) -> np.ndarray:
        """``g(q)`` ``(..., n)`` for ``q`` ``(..., n)`` and the parameters."""
        return self._call("g", (q,), ("q",), params, (self.n,), out)


def _values(dyn, values: Mapping | None) -> dict | None:
    """symengine substitutions for the parameter symbols (None: leave them all free);
    ModelError names what is missing."""
    params = list(dyn.parameters)
    if not params:
        if values:
            raise ModelError(f"to_numeric: {dyn.robot_name} has no parameter symbols, "
                             f"given values for {sorted(map(str, values))}", "values", values)
        return {}
    if values is None:
        return None
    values = dict(values)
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
    free = tuple(se.Symbol(str(p)) for p in dyn.parameters) if subs is None else ()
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
    source, ops = _codegen.generate(n, ch.revolute, ch.s, ch.c, ch.q, ch.qd, blocks, backend,
                                    free)
    module = _codegen.load_source(source, persist=backend == "numba")
    if free:
        return ParametricDynamics(dyn.robot_name, n, module, backend, ops, source,
                                  tuple(map(str, free)))
    return NumericDynamics(dyn.robot_name, n, module, backend, ops, source)

