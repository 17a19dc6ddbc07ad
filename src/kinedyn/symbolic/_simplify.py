"""Simplification of the normal-form expressions to the compact forms of the textbooks.

The engine's normal form already has every ``sin^2 + cos^2`` reduced. What is left to do is
cosmetic and cheap on small expressions: fold ``cos a cos b - sin a sin b`` into
``cos(a + b)`` (sympy's ``TR10i``), then pick the most compact of a few collections (by the
mass symbols, by the trigonometric factors, by the joint rates), each with common factors
pulled out. ``trigsimp``/``simplify`` on whole matrices is what makes other tools slow; it
is never called here.
"""
from __future__ import annotations

import sympy as sp
from sympy.simplify.fu import TR10i

__all__ = ["textbook", "BOUNDED_OPS", "READABLE_OPS", "SMALL_CHAIN_OPS"]

# For n > 3, only entries at most this big get the textbook treatment (its cost grows
# quickly with the number of terms); the rest keep the normal form. Sizes are symengine's
# count_ops of the normal form (sin q_i counted as a symbol: about half of sympy's count).
BOUNDED_OPS = 120
# The same bound for the entries of M and g (and P), the ones people read: about 0.4 s for
# puma560's M11 (446 -> 205 sympy operations), 5 s in all for the Panda.
READABLE_OPS = 300
# For chains of up to 3 joints: every textbook example is far below this; only a chain with
# arbitrary (non-DH) float geometry reaches it.
SMALL_CHAIN_OPS = 250
# Expressions at most this big also try sympy's factor().
FACTOR_OPS = 40


def textbook(e: sp.Expr, masses=(), rates=()) -> sp.Expr:
    """A compact, equivalent form of ``e``: angle sums folded, coefficients collected."""
    if not isinstance(e, sp.Basic) or e.is_number or not e.is_Add:
        return sp.factor_terms(e) if isinstance(e, sp.Basic) and not e.is_number else e
    f = TR10i(e)
    by_mass = sp.collect(f, list(masses), func=sp.factor_terms) if masses else None
    cands = [f, sp.factor_terms(f)]
    trig = sorted(f.atoms(sp.sin, sp.cos), key=sp.default_sort_key)
    if trig:
        cands.append(sp.collect(f, trig, func=sp.factor_terms))
    rates = [r for r in rates if f.has(r)]
    if rates:
        cands.append(sp.collect(f, rates, func=sp.factor_terms))
    if sp.count_ops(f) <= FACTOR_OPS:
        # Small enough for factor(): I2 (qd1 + qd2)^2 / 2 rather than its expansion.
        cands.append(sp.factor(f))
        if masses:
            cands.append(sp.collect(f, list(masses), func=sp.factor))
    best = min(cands, key=sp.count_ops)
    # Textbooks group by the masses (M11 = m1 lc1^2 + m2 (...) + I1 + I2); keep that grouping
    # unless it costs more than one extra operation.
    if by_mass is not None and sp.count_ops(by_mass) <= sp.count_ops(best) + 1:
        return by_mass
    return best
