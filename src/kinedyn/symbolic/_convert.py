"""From the engine's symengine polynomials to sympy expressions, fast.

A normal-form entry is a sum of monomials ``coef * prod(base**k)`` over a fixed set of bases
(``sin q_i``, ``cos q_i``, ``q_i``, ``qd_i``, parameters). Building each term with sympy's
canonical ordering and ``_from_args`` skips the generic flattening of ``Add``/``Mul``
(which re-derives what the normal form already guarantees: distinct monomials, one power
per base), about three times faster than ``_sympy_()`` on a 7-DoF arm's Coriolis matrix.
The result is the same canonical sympy object (``==`` holds; the tests check it).
"""
from __future__ import annotations

import sympy as sp
import symengine as se
from sympy.core.add import _addsort
from sympy.core.mul import _mulsort

__all__ = ["Converter"]


class Converter:
    """``convert(e)``: the sympy form of a symengine normal-form expression.

    Args:
        bases: symengine atom -> sympy expression (``_s1 -> sin(q1)``, ``m1 -> m1`` with its
            assumptions, ...).
        fallback: sympy symbol -> sympy expression, applied to anything that is not a plain
            polynomial in the bases (for instance ``cos(alpha)`` of a symbolic DH angle).
    """

    def __init__(self, bases: dict, fallback: dict):
        self.bases = dict(bases)
        self.fallback = fallback
        self._powers: dict = {}

    def slow(self, e):
        out = e._sympy_()
        return out.xreplace(self.fallback) if self.fallback else out

    def _factor(self, b, k):
        key = (b, k)
        f = self._powers.get(key)
        if f is None:
            base = self.bases.get(b)
            if base is None:
                base = self.slow(b)
            f = base if k == 1 else sp.Pow(base, k)
            self._powers[key] = f
        return f

    def __call__(self, e):
        if not isinstance(e, se.Basic):
            return sp.sympify(e)
        if e.is_Number:
            return self.slow(e)
        if not (e.is_Add or e.is_Mul or e.is_Pow or e.is_Symbol):
            return self.slow(e)
        number = None
        terms = []
        for mono, coef in e.as_coefficients_dict().items():
            if coef == 0:
                continue
            if isinstance(coef, int):
                c = sp.Integer(coef)
            else:
                c = sp.Float(float(coef)) if coef.is_Float else coef._sympy_()
            if mono == 1:
                number = c
                continue
            factors = []
            for b, k in mono.as_powers_dict().items():
                if not (isinstance(k, int) or k.is_Integer):
                    return self.slow(e)
                factors.append(self._factor(b, int(k)))
            if any(not (f.is_Symbol or f.is_Pow or f.is_Function) for f in factors):
                return self.slow(e)  # a base converted to a product: let sympy flatten
            _mulsort(factors)
            args = factors if (c == 1 and not c.is_Float) else [c] + factors
            terms.append(sp.Mul._from_args(args) if len(args) > 1 else args[0])
        if not terms:
            return number if number is not None else sp.S.Zero
        _addsort(terms)
        if number is not None:
            terms.insert(0, number)
        return terms[0] if len(terms) == 1 else sp.Add._from_args(terms)

