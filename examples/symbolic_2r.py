"""Derive the planar arm's M, C and g by Euler-Lagrange, in its symbols, and print LaTeX.

Run: python examples/symbolic_2r.py
"""
import sympy as sp

import kinedyn as kd

dyn = kd.symbolic.derive(kd.models.planar2r(symbolic=True))
print("M(q) =")
sp.pprint(dyn.M)
print("C(q, qd) =")
sp.pprint(dyn.C)
print("g(q) =")
sp.pprint(dyn.g)
print(dyn.latex())
