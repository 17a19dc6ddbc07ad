"""Symbolic Euler-Lagrange: derivation time, expression size, speed of the generated code.

- ``derive`` wall time (M, C, g, K, P as sympy expressions, simplification included) for
  planar2r, planar3r, puma560, ur5 and panda (the zoo models), and its phases; the budgets of
  issue 5 are 5 s for puma560 and 30 s for ur5 and panda (SymPyBotics, not installed here,
  is quoted at about 4 s for puma560 with unsimplified Newton-Euler code).
- Expression sizes: sympy ``count_ops`` of M, C, g, and the operations of the generated code
  after common-subexpression elimination.
- ``to_numeric``: generation time, and for n <= 3 the generated numba kernels per call and
  batched against kinedyn's numeric algorithms (``kd.mass_matrix``, ``kd.coriolis_matrix``,
  ``kd.gravity_vector``). ``ratio`` is generated / numeric (below 1: generated is faster).
- The common-subexpression form (``dyn.cse()``: M, C, g as shared subexpressions
  ``x_k``) for puma560, ur5 and panda: build time, number of subexpressions, its
  ``count_ops`` against the expanded M + C + g, and what ``latex()``/``text()`` print with it
  (their default for n > 3): size in characters and time (first call, cse included). The
  full-matrix LaTeX is the anchor for puma560 and ur5 (panda's is 9 MB and 18 s: skipped).
- symengine against sympy on the engine's core operation (expanding products of normal-form
  polynomials, taken from puma560's mass matrix).

Rows: ``robot, what, value, unit`` (plus ``anchor, anchor_value, ratio`` where compared).
"""
from __future__ import annotations

import time

import numpy as np

try:
    from benchmarks._timing import best_us
except ImportError:  # run as a script from benchmarks/
    from _timing import best_us

import kinedyn as kd

ROBOTS = ("planar2r", "planar3r", "puma560", "ur5", "panda")


def _r(robot, what, value, unit, **anchor):
    out = {"robot": robot, "what": what, "value": float(value), "unit": unit}
    if anchor:
        out.update(anchor)
        out["ratio"] = float(value) / float(anchor["anchor_value"])
    return out


def derivation_rows(names) -> tuple[list[dict], dict]:
    rows, dyns = [], {}
    for name in names:
        robot = kd.models.load(name)
        t0 = time.perf_counter()
        dyn = kd.symbolic.derive(robot)
        dt = time.perf_counter() - t0
        dyns[name] = dyn
        rows.append(_r(name, "derive (M, C, g, K, P)", dt, "s"))
        for phase in ("derivation", "conversion", "simplification"):
            rows.append(_r(name, f"  phase: {phase}", dyn.timings[phase], "s"))
        for k, v in dyn.count_ops().items():
            if k in ("M", "C", "g"):
                rows.append(_r(name, f"count_ops {k}", v, "ops"))
        t0 = time.perf_counter()
        num = dyn.to_numeric()
        rows.append(_r(name, f"to_numeric ({num.backend}) generation", time.perf_counter() - t0,
                       "s"))
        rows.append(_r(name, "generated code after cse", num.ops, "ops"))
        q = np.zeros(robot.n)
        t0 = time.perf_counter()
        num.mass_matrix(q), num.coriolis_matrix(q, q), num.gravity_vector(q)
        rows.append(_r(name, "first calls (compile or load cache)", time.perf_counter() - t0,
                       "s"))
        dyns[name] = (robot, dyn, num)
    return rows, dyns


def evaluation_rows(dyns, quick: bool) -> list[dict]:
    rows = []
    batch = 1_000 if quick else 10_000
    rng = np.random.default_rng(0)
    for name, (robot, dyn, num) in dyns.items():
        if robot.n > 3:
            continue
        q, qd = rng.uniform(-3, 3, (2, robot.n))
        Q, QD = rng.uniform(-3, 3, (2, batch, robot.n))
        pairs = (
            ("mass_matrix", lambda a, b: num.mass_matrix(a), lambda a, b: kd.mass_matrix(robot, a)),
            ("coriolis_matrix", num.coriolis_matrix,
             lambda a, b: kd.coriolis_matrix(robot, a, b)),
            ("gravity_vector", lambda a, b: num.gravity_vector(a),
             lambda a, b: kd.gravity_vector(robot, a)),
        )
        for algo, ours, theirs in pairs:
            assert np.allclose(ours(q, qd), theirs(q, qd), atol=1e-10), (name, algo)
            assert np.allclose(ours(Q, QD), theirs(Q, QD), atol=1e-10), (name, algo)
            rows.append(_r(name, f"{algo} per call", best_us(lambda: ours(q, qd)), "us",
                           anchor=f"kd.{algo}", anchor_value=best_us(lambda: theirs(q, qd))))
            rows.append(_r(name, f"{algo} batch {batch}",
                           best_us(lambda: ours(Q, QD), number=5) / batch, "us/config",
                           anchor=f"kd.{algo}",
                           anchor_value=best_us(lambda: theirs(Q, QD), number=5) / batch))
    return rows


CSE_ROBOTS = ("puma560", "ur5", "panda")
FULL_LATEX_ANCHOR = ("puma560", "ur5")


def cse_rows(dyns) -> list[dict]:
    rows = []
    for name in CSE_ROBOTS:
        if name not in dyns:
            continue
        _, dyn, _ = dyns[name]
        t0 = time.perf_counter()
        tex = dyn.latex()  # builds (and caches) the cse form first
        t_tex = time.perf_counter() - t0
        form = dyn.cse()
        t0 = time.perf_counter()
        txt = dyn.text()
        t_txt = time.perf_counter() - t0
        ops = dyn.count_ops()
        rows.append(_r(name, "cse form build (M, C, g)", form.seconds, "s"))
        rows.append(_r(name, "cse form subexpressions", len(form.replacements), "count"))
        rows.append(_r(name, "cse form count_ops", form.count_ops(), "ops",
                       anchor="expanded M + C + g", anchor_value=ops["M"] + ops["C"] + ops["g"]))
        if name in FULL_LATEX_ANCHOR:
            t0 = time.perf_counter()
            full = dyn.latex(cse=False)
            t_full = time.perf_counter() - t0
            rows.append(_r(name, "latex() size (cse form)", len(tex), "chars",
                           anchor="latex(cse=False)", anchor_value=len(full)))
            rows.append(_r(name, "latex() time (cse form, first call)", t_tex, "s",
                           anchor="latex(cse=False)", anchor_value=t_full))
        else:
            rows.append(_r(name, "latex() size (cse form)", len(tex), "chars"))
            rows.append(_r(name, "latex() time (cse form, first call)", t_tex, "s"))
        rows.append(_r(name, "text() size (cse form)", len(txt), "chars"))
        rows.append(_r(name, "text() time (cse form cached)", t_txt, "s"))
    return rows


def engine_rows(dyn) -> list[dict]:
    """symengine vs sympy expanding products of normal-form polynomials (puma560's M)."""
    import symengine as se
    import sympy as sp

    ch = dyn._chain
    a = [ch.M[0][0], ch.M[0][1], ch.M[1][1], ch.M[1][2], ch.M[2][2]]
    b = [x._sympy_() for x in a]

    def run(lib, xs):
        t0 = time.perf_counter()
        for x in xs:
            for y in xs:
                lib.expand(x * y)
        return time.perf_counter() - t0

    t_se = min(run(se, a) for _ in range(3))
    t_sp = []
    for _ in range(2):
        sp.core.cache.clear_cache()  # sympy caches expand(): time the real work
        t_sp.append(run(sp, b))
    t_sp = min(t_sp)
    return [_r("puma560", "expand 25 products of M entries (symengine)", t_se, "s",
               anchor="sympy.expand", anchor_value=t_sp)]


def run(quick: bool = False) -> list[dict]:
    rows, dyns = derivation_rows(ROBOTS[:3] if quick else ROBOTS)
    rows += evaluation_rows(dyns, quick)
    rows += cse_rows(dyns)
    rows += engine_rows(dyns["puma560"][1])
    return rows


def _print(rows):
    for r in rows:
        extra = ""
        if "anchor" in r:
            extra = f"   vs {r['anchor']}: {r['anchor_value']:.4g} (ratio {r['ratio']:.2f})"
        print(f"{r['robot']:<9} {r['what']:<42} {r['value']:>12.4g} {r['unit']:<10}{extra}")


if __name__ == "__main__":
    import sys

    _print(run(quick="--quick" in sys.argv))
