"""Where a first call's compilation goes: numba's compile events around one workload.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/compile_events.py [simulate|first-calls|tour-core|tour-ik]

Prints the wall time of the first call and, per compiled function, the time from the start
to the end of its compilation (inclusive of the callees compiled within it), largest first.
Run it with an empty numba cache (as above), or it measures loading from the disk cache.
"""
from __future__ import annotations

import collections
import sys
import time

import numpy as np
from numba.core import event


def main(argv=None) -> int:
    which = (argv or sys.argv[1:] or ["simulate"])[0]
    times: dict = collections.defaultdict(float)
    starts: dict = {}

    class Listener(event.Listener):
        def on_start(self, ev):
            starts[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()

        def on_end(self, ev):
            d = ev.data["dispatcher"]
            t0 = starts.pop((id(d), str(ev.data["args"])), time.perf_counter())
            times[f"{d.py_func.__module__}.{d.py_func.__name__}"] += time.perf_counter() - t0

    event.register("numba:compile", Listener())
    import kinedyn as kd

    t0 = time.perf_counter()
    if which == "simulate":
        from kinedyn.control import PDGravity, simulate
        arm = kd.models.planar2r()
        simulate(arm, [0, 0], [0, 0], np.linspace(0, 1, 11),
                 PDGravity(arm, 100.0, 20.0, [0.5, 0.3]), method="rk4")
    elif which == "first-calls":
        r = kd.models.load("puma560")
        q, qd = np.full(r.n, 0.3), np.full(r.n, -0.2)
        for f in (lambda: kd.fk(r, q), lambda: kd.link_poses(r, q),
                  lambda: kd.jacobian(r, q), lambda: kd.jacobian_dot_qd(r, q, qd),
                  lambda: kd.rnea(r, q, qd, qd), lambda: kd.mass_matrix(r, q),
                  lambda: kd.coriolis_matrix(r, q, qd), lambda: kd.gravity_vector(r, q),
                  lambda: kd.forward_dynamics(r, q, qd, qd),
                  lambda: kd.kinetic_energy(r, q, qd), lambda: kd.potential_energy(r, q),
                  lambda: kd.regressor(r, q, qd, qd)):
            f()
    elif which == "tour-core":  # the tour's first five sections (the tour of 0.1.0)
        from kinedyn import tour
        for section in tour.SECTIONS[:5]:
            section()
    elif which == "tour-ik":
        r = kd.models.load("puma560")
        kd.ik_analytic(r, kd.fk(r, np.full(6, 0.3)))
    else:
        print(f"unknown workload {which!r}: simulate, first-calls, tour-core or tour-ik",
              file=sys.stderr)
        return 2
    print(f"{which}: first call {time.perf_counter() - t0:.2f} s")
    for name, dt in sorted(times.items(), key=lambda kv: -kv[1])[:40]:
        print(f"{dt:7.2f} s  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
