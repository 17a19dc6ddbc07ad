"""The course's planar two-link arm: kinematics, both IK branches, and its dynamic model.

Run: python examples/planar_arm.py
"""
import numpy as np

import kinedyn as kd

arm = kd.models.planar2r(l1=1.0, l2=0.8, lc1=0.5, lc2=0.4, m1=2.0, m2=1.5, I1=0.2, I2=0.1)
q = np.array([0.4, 0.9])
qd = np.array([0.5, -1.2])

X_BE = kd.fk(arm, q)
print("end effector (x1, x2):", X_BE[:2, 3], " orientation x3 = q1 + q2 =", q.sum())
print("Jacobian rows [v; w]:\n", kd.jacobian(arm, q).round(6))

for branch in kd.ik_analytic(arm, X_BE[:2, 3]):
    print("IK branch q =", branch.round(6), "-> reaches", kd.fk(arm, branch)[:2, 3].round(12))

M = kd.mass_matrix(arm, q)
C = kd.coriolis_matrix(arm, q, qd)
g = kd.gravity_vector(arm, q)
print("M(q) =\n", M.round(6))
print("C(q, qd) (Christoffel) =\n", C.round(6))
print("g(q) =", g.round(6))
tau = kd.rnea(arm, q, qd, np.zeros(2))
print("tau = C qd + g at rest acceleration:", tau.round(6), "=", (C @ qd + g).round(6))
