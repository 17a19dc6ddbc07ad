"""Issue 20 item 4: a report whose alpha is not available (a singular M) still prints in the
tour and in the benchmark rows, with the reason instead of a number."""
from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path

import numpy as np

import kinedyn as kd
from kinedyn.properties import _tour

FAST = dict(samples=32, seed=0, boxes=40)


def massless_tip(robot):
    """``robot`` with a last link that carries nothing: M is singular (joint q_n moves no
    inertia), so alpha has no value."""
    last = robot.links[-1]
    links = robot.links[:-1] + (dataclasses.replace(last, mass=0.0, com=np.zeros(3),
                                                    inertia=np.zeros((3, 3))),)
    return robot.replace(links=links)


def test_tour_line_of_an_unavailable_alpha_says_why():
    rep = kd.certify(massless_tip(kd.models.planar2r()), **FAST)
    assert rep[2].estimate["alpha"] is None          # (the case the line used to crash on)
    line = _tour._line(rep, "alpha")
    assert "not available" in line and "singular" in line
    # the other constants of the same report keep their numbers and gaps
    assert "rigorous bound <=" in _tour._line(rep, "beta")


def test_bench_certify_rows_of_an_unavailable_alpha(monkeypatch):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        bench = importlib.import_module("bench_certify")
    finally:
        sys.path.pop(0)
    arm = massless_tip(kd.models.planar2r())
    real = kd.certify
    monkeypatch.setattr(bench, "ROBOTS", ("planar2r",))
    monkeypatch.setattr(bench.kd.models, "load", lambda name: arm)
    monkeypatch.setattr(bench, "certify", lambda robot, **kw: real(robot, **{**kw, **FAST}))
    rows = bench.run(quick=True)
    alpha = [r for r in rows if r["what"] == "alpha gap"]
    assert len(alpha) == 1 and alpha[0]["value"] is None and "singular" in alpha[0]["note"]
    beta = [r for r in rows if r["what"] == "beta gap"][0]
    assert beta["value"] >= 0 and beta["bound"] >= beta["estimate"]
