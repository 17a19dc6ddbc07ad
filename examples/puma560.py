"""PUMA 560: the eight closed-form IK solutions of one pose, gravity torques, a batched call.

Run: python examples/puma560.py
"""
import numpy as np

import kinedyn as kd

puma = kd.models.load("puma560")
q = np.array([0.3, -0.6, 0.4, 0.5, -0.7, 0.2])
X_BE = kd.fk(puma, q)
solutions = kd.ik_analytic(puma, X_BE, respect_limits=False)
print(f"{len(solutions)} solutions reach the pose of q = {q}:")
for s in solutions:
    err = np.max(np.abs(kd.fk(puma, s) - X_BE))
    print("  ", s.round(4), f"pose error {err:.1e}")

print("gravity torques g(q) [N m]:", kd.gravity_vector(puma, q).round(4))
Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (10_000, 6))
print("M(q) for 10 000 configurations in one call:", kd.mass_matrix(puma, Q).shape)
