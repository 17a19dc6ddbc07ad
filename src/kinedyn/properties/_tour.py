"""The ``kinedyn tour`` section on certificates: planar2r and puma560 certified."""
from __future__ import annotations

import numpy as np

import kinedyn as kd
from kinedyn.properties.certify import certify

__all__ = ["tour_section"]

BOXES = 300  # puma560's branch-and-bound budget per constant in the tour


def _line(rep, key) -> str:
    for e in rep.properties:
        if key in e.estimate:
            est = e.estimate[key]
            if est is None:  # (alpha of a singular M: no constant, and the entry says why)
                why = e.unavailable.get(key, "not available")
                return f"    {key:<10} not available: {why}"
            b = None if e.bound is None else e.bound.get(key)
            if b is None:
                return f"    {key:<10} estimate {est:<11.6g} (no bound)"
            gap = abs(b - est) / abs(est) * 100 if est else float("inf")
            side = ">=" if key == "alpha" else "<="
            return (f"    {key:<10} estimate {est:<11.6g} rigorous bound {side} {b:<11.6g} "
                    f"gap {gap:.2g} %")
    raise KeyError(key)


def _verdicts(rep) -> str:
    """``"proved: 1, 2; sampled: 3"``: which properties each verdict covers."""
    out = []
    for word in ("proved", "sampled", "unproved"):
        nums = [str(e.number) for e in rep if e.holds == word]
        if nums:
            out.append(f"{word}: {', '.join(nums)}")
    return "; ".join(out)


def tour_section() -> str:
    """Text of the tour section: certify SPEC.md's arm and the PUMA 560, with numbers."""
    head = "== Certificates of the properties (kd.properties.certify) " + "=" * 17
    arm = kd.models.planar2r()
    rep = certify(arm, samples=1024, seed=0)
    a = (0.5 * 1.0 + 1.0 * 1.0) * 9.81
    b = 1.0 * 0.5 * 9.81
    lines = [head, f"planar2r ({rep.seconds:.1f} s, over the {rep.domain}): holds: {rep.holds} "
             f"({_verdicts(rep)})"]
    lines += [_line(rep, k) for k in ("alpha", "beta", "k_M", "k_c", "k2", "k", "k_g")]
    lines.append("    (k2: ||C(x, z) w - C(y, v) w|| <= k_c ||z - v|| ||w|| + k2 ||x - y|| ||w|| "
                 "||z||)")
    lines.append(f"    SPEC closed form: k = sqrt((a + b)^2 + b^2) = {np.hypot(a + b, b):.6g}; "
                 f"the book's beta_book = {rep[2].estimate['beta_book']:.4g}, "
                 f"k_c_book = {rep[4].estimate['k_c_book']:.4g} "
                 f"({rep[4].estimate['k_c_book'] / rep[4].estimate['k_c']:.2g}x k_c)")
    lines.append(f"    Mdot - 2C skew: max |N + N^T| = {rep[3].estimate['skew_residual']:.2g}; "
                 f"Y theta = tau to {rep[6].estimate['regressor_residual']:.2g}")
    puma = kd.models.load("puma560")
    # A small budget: branch and bound now spends all of it, and 1500 boxes took over
    # three minutes of a first tour (the bounds' gaps are printed as they are).
    rp = certify(puma, samples=1024, seed=0, boxes=BOXES)
    lines.append(f"puma560 ({rp.seconds:.1f} s, 1024 samples, {BOXES} boxes per constant, over "
                 f"the joint-limit box): holds: {rp.holds} ({_verdicts(rp)})")
    lines += [_line(rp, k) for k in ("alpha", "beta", "k_M", "k_c", "k", "k_g")]
    if rp[1].holds != "proved":
        lines.append("    (positive definiteness: sampled; the rigorous bound of alpha is not "
                     "positive, the wrist's inertias are 1e5 times smaller than the arm's)")
    lines.append("  `kinedyn certify MODEL` prints the whole table; the bounds are rigorous "
                 "(branch and bound on the exact Fourier expansion of M and g). 'proved': a "
                 "bound shows it on the whole domain; 'sampled': true at every sample only.")
    return "\n".join(lines)
