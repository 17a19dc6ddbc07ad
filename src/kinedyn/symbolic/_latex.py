"""LaTeX of a derivation: the lines of an ``align*`` environment (amsmath)."""
from __future__ import annotations

import sympy as sp
from sympy.printing.latex import LatexPrinter

__all__ = ["latex_lines", "CourseMatrix", "course_matrix", "CourseArray", "course_array",
           "symbol_names"]

# Matrices up to this size print as bmatrix; bigger ones entry by entry.
_MATRIX_MAX_N = 3


def symbol_names(dyn) -> dict:
    """LaTeX of ``dyn``'s symbols in the course's notation: ``q_{1}``, ``\\dot{q}_{1}``,
    ``\\ell_{1}``, ``\\ell_{c1}`` (sympy's own printer writes ``qd_{1}``, ``lc_{1}``)."""
    names = {}
    for i, (q, qd) in enumerate(zip(dyn.q, dyn.qd)):
        names[q] = f"q_{{{i + 1}}}"
        names[qd] = f"\\dot{{q}}_{{{i + 1}}}"
    for p in dyn.parameters:
        s = str(p)
        # l1 -> \ell_{1}, lc1 -> \ell_{c1}, g0 -> g_{0}: the course's notation.
        head = s.rstrip("0123456789")
        tail = s[len(head):]
        if head == "l":
            names[p] = f"\\ell_{{{tail}}}" if tail else "\\ell"
        elif head == "lc":
            names[p] = f"\\ell_{{c{tail}}}"
    return names


def _printer(dyn):
    names = symbol_names(dyn)
    # One printer for all the entries: building one per call costs more than printing
    # the thousands of small subexpressions of a 7-joint arm.
    return LatexPrinter({"symbol_names": names}).doprint


class CourseMatrix(sp.ImmutableDenseMatrix):
    """An immutable sympy matrix that prints in LaTeX with the course's symbols, as
    :meth:`SymbolicDynamics.latex` does: in sympy's ``latex()`` and so in Jupyter, where
    ``dyn.M`` as the last expression of a cell shows ``\\ell_{c1}`` and ``\\dot{q}_{1}``
    rather than sympy's ``lc_{1}`` and ``qd_{1}``. Otherwise a plain
    ``sympy.ImmutableMatrix`` (equal to one with the same entries); matrices computed from it
    print with sympy's names."""

    def _latex(self, printer):  # sympy's printers call ``expr._latex(printer)`` first
        return _course_printer(self, printer)._print_MatrixBase(self)


def _course_printer(obj, printer) -> LatexPrinter:
    """``printer``, or one with its settings that also writes ``obj``'s course names."""
    names = obj.__dict__.get("_kd_names")
    if not names:
        return printer
    keep = {k: v for k, v in printer._settings.items() if k in LatexPrinter._default_settings}
    return LatexPrinter({**keep, "symbol_names": {**(keep.get("symbol_names") or {}),
                                                  **names}})


def course_matrix(A, names: dict):
    """``A`` as a :class:`CourseMatrix` printing its symbols as ``names`` (None stays)."""
    if A is None:
        return None
    out = CourseMatrix(*A.shape, list(A))
    out._kd_names = names
    return out


class CourseArray(sp.ImmutableDenseNDimArray):
    """An immutable sympy N-dimensional array (:attr:`SymbolicDynamics.christoffel`) that
    prints in LaTeX with the course's symbols, like :class:`CourseMatrix`; otherwise a plain
    ``sympy.ImmutableDenseNDimArray`` (equal to one with the same entries). Its slices and
    arrays computed from it print with sympy's names."""

    def _latex(self, printer):
        return _course_printer(self, printer)._print_NDimArray(self)


def course_array(entries, shape, names: dict) -> CourseArray:
    """``entries`` (flat, row-major) as a :class:`CourseArray` of ``shape`` printing its
    symbols as ``names``."""
    out = CourseArray(list(entries), tuple(shape))
    out._kd_names = names
    return out


def _matrix(tex, A, name: str, sym: bool) -> list[str]:
    n, m = A.shape
    if n <= _MATRIX_MAX_N and m <= _MATRIX_MAX_N:
        rows = " \\\\ ".join(" & ".join(tex(A[r, k]) for k in range(m)) for r in range(n))
        return [f"{name} &= \\begin{{bmatrix}} {rows} \\end{{bmatrix}}"]
    base = name.split("(")[0]
    out = []
    for r in range(n):
        for k in range(m):
            if sym and k < r:
                continue
            if A[r, k] == 0:
                continue
            idx = f"{r + 1}{k + 1}" if m > 1 else f"{r + 1}"
            out.append(f"{base}_{{{idx}}} &= {tex(A[r, k])}")
    return out or [f"{name} &= 0"]


def latex_lines(dyn, steps: bool, form=None) -> list[str]:
    """``lhs &= rhs`` lines: the steps (optional), then K, P, M, C and g.

    With ``form`` (a :class:`~kinedyn.symbolic.CSEForm`) M, C and g are written in its
    subexpressions ``x_{k}``, listed first, and K as ``½ q̇ᵀ M q̇`` (its expansion is as big
    as M's).
    """
    tex = _printer(dyn)
    lines: list[str] = []
    if steps:
        st = dyn.steps
        for i in range(dyn.n):
            k = i + 1
            lines.append(f"p_{{c{k}}} &= {tex(st.p_c[i])}")
            lines.append(f"v_{{c{k}}} &= {tex(st.v_c[i])}")
            lines.append(f"\\omega_{{{k}}} &= {tex(st.w[i])}")
            lines.append(f"K_{{{k}}} &= \\tfrac{{1}}{{2}} m_{{{k}}} v_{{c{k}}}^T v_{{c{k}}}"
                         f" + \\tfrac{{1}}{{2}} \\omega_{{{k}}}^T I_{{c{k}}} \\omega_{{{k}}}"
                         f" = {tex(st.K_trans[i])} + {tex(st.K_rot[i])}")
            lines.append(f"P_{{{k}}} &= {tex(st.P_link[i])}")
    if form is None:
        lines.append(f"K &= \\tfrac{{1}}{{2}} \\dot{{q}}^T M(q) \\dot{{q}} = {tex(dyn.K)}")
    else:
        lines.append("K &= \\tfrac{1}{2} \\dot{q}^T M(q) \\dot{q}")
    lines.append(f"P &= {tex(dyn.P)}")
    if steps:
        lines.append("L &= K - P")
    M, C, g = (dyn.M, dyn.C, dyn.g) if form is None else (form.M, form.C, form.g)
    if form is not None:
        lines += [f"{tex(x)} &= {tex(e)}" for x, e in form.replacements]
    if M is not None:
        lines += _matrix(tex, M, "M(q)", True)
    if C is not None:
        lines += _matrix(tex, C, "C(q, \\dot{q})", False)
    if g is not None:
        lines += _matrix(tex, g, "g(q)", False)
    return lines
