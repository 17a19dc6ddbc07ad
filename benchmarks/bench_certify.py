"""Certificates of SPEC.md section 4 (``kinedyn.properties.certify``) with default settings.

For each robot: the wall time of one ``certify(robot)`` with the defaults (4096 samples,
15000 boxes per constant; issue 11's budget is 30 s for a 6-DoF arm), after one small
warm-up run that compiles the kernels, and for each constant its estimate, rigorous bound and the
relative gap ``|bound - estimate| / estimate``. No anchor: no other library computes these.

Rows: ``robot, what, value, unit`` (``what`` = ``seconds``, ``routes`` (the route that gave
alpha's and beta's bounds, in ``note``) or ``<constant> gap``, with the estimate and the bound).
"""
from __future__ import annotations

import time

import kinedyn as kd
from kinedyn.properties import certify

ROBOTS = ("planar2r", "puma560", "ur5", "panda")
KEYS = ("alpha", "beta", "k_M", "k_c", "k", "k_g", "k2", "beta_book", "k_M_book", "k_c_book",
        "k_g_book")


def run(quick: bool = False) -> list[dict]:
    rows = []
    for name in ROBOTS[:2] if quick else ROBOTS:
        robot = kd.models.load(name)
        certify(robot, samples=32, seed=0, boxes=10)  # compiles the kernels
        t0 = time.perf_counter()
        rep = certify(robot, seed=0) if not quick else certify(robot, seed=0, samples=1024,
                                                                boxes=1500)
        dt = time.perf_counter() - t0
        rows.append({"robot": name, "what": "seconds", "value": dt, "unit": "s",
                     "estimate": "", "bound": "", "holds": str(rep.holds)})
        # (which route gave alpha's and beta's bounds, with its boxes)
        routes = next((s.split("Routes that gave the bounds: ")[1].split(", the others")[0]
                       for s in rep.notes if "Routes that gave the bounds: " in s), "")
        rows.append({"robot": name, "what": "routes", "value": None, "unit": "",
                     "estimate": "", "bound": "", "holds": "", "note": routes})
        for key in KEYS:
            for e in rep.properties:
                if key in e.estimate and e.bound is not None:
                    est, b = e.estimate[key], e.bound[key]
                    if est is None or b is None:
                        # (alpha of a singular M has no value: the row says why, no gap)
                        rows.append({"robot": name, "what": f"{key} gap", "value": None,
                                     "unit": "rel", "estimate": est, "bound": b,
                                     "holds": str(e.holds),
                                     "note": e.unavailable.get(key, "not available")})
                        continue
                    rows.append({"robot": name, "what": f"{key} gap",
                                 "value": abs(b - est) / abs(est) if est else
                                 (0.0 if b == est else float("inf")), "unit": "rel",
                                 "estimate": est, "bound": b, "holds": str(e.holds)})
    return rows


if __name__ == "__main__":
    for r in run():
        print(r)
