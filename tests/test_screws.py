"""Robots from screw axes (``Robot.from_screws``) and helical joints.

The oracle is the Modern Robotics library (``modern_robotics``): its documented examples
(the docstrings of FKinSpace ... ForwardDynamics) and its functions run on random chains with
helical joints (its functions take screws with a pitch directly). Then the course's
identities on random helical chains, every kernel that reads the joint kind (Jacobian,
J_dot qd, RNEA, CRBA, Coriolis, gravity, ABA, energies, regressor, derivatives, IK, the
generated per-robot code, the simulation) and the symbolic model, and the error paths.
"""
import numpy as np
import pytest
import sympy as sp

import kinedyn as kd
from kinedyn.compiled import C_GEAR, compiled

mr = pytest.importorskip("modern_robotics")

TOL = 1e-9


def _close(a, b, what, tol=TOL):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= tol * scale, (what, err, a, b)


def _moved(Js, p):
    """MR's space Jacobian ``[w; v_s]`` as kinedyn's: velocity of the tool point ``p``,
    rows ``[v; w]``."""
    w = Js[:3]
    return np.vstack([Js[3:] + np.cross(w.T, p).T, w])


def _body(Jb):
    return np.vstack([Jb[3:], Jb[:3]])


def _wrench(F):
    """MR's wrench ``[m; f]`` as kinedyn's ``[f; m]``."""
    return np.concatenate([F[3:], F[:3]])


# --- the documented examples ---------------------------------------------------------------

M_FK = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1]], dtype=float)
S_FK = np.array([[0, 0, 1, 4, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, -1, -6, 0, -0.1]],
                dtype=float).T
B_FK = np.array([[0, 0, -1, 2, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0.1]],
                dtype=float).T
Q_FK = np.array([np.pi / 2.0, 3, np.pi])
T_FK = np.array([[0, 1, 0, -5], [1, 0, 0, 4], [0, 0, -1, 1.68584073], [0, 0, 0, 1]])

S_J = np.array([[0, 0, 1, 0, 0.2, 0.2], [1, 0, 0, 2, 0, 3], [0, 1, 0, 0, 2, 1],
                [1, 0, 0, 0.2, 0.3, 0.4]], dtype=float).T
Q_J = np.array([0.2, 1.1, 0.1, 1.2])
JB_DOC = np.array([[-0.04528405, 0.99500417, 0, 1],
                   [0.74359313, 0.09304865, 0.36235775, 0],
                   [-0.66709716, 0.03617541, -0.93203909, 0],
                   [2.32586047, 1.66809, 0.56410831, 0.2],
                   [-1.44321167, 2.94561275, 1.43306521, 0.3],
                   [-2.06639565, 1.82881722, -1.58868628, 0.4]])
JS_DOC = np.array([[0, 0.98006658, -0.09011564, 0.95749426],
                   [0, 0.19866933, 0.4445544, 0.28487557],
                   [1, 0, 0.89120736, -0.04528405],
                   [0, 1.95218638, -2.21635216, -0.51161537],
                   [0.2, 0.43654132, -2.43712573, 2.77535713],
                   [0.2, 2.96026613, 3.23573065, 2.22512443]])

# The 3-link (UR5 shoulder and elbow) robot of InverseDynamics ... ForwardDynamics. Its
# first screw [1, 0, 1, 0, 1, 0] has |w| = sqrt(2): an explicit gear ratio for kinedyn.
MLIST = np.array([
    [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.089159], [0, 0, 0, 1]],
    [[0, 0, 1, 0.28], [0, 1, 0, 0.13585], [-1, 0, 0, 0], [0, 0, 0, 1]],
    [[1, 0, 0, 0], [0, 1, 0, -0.1197], [0, 0, 1, 0.395], [0, 0, 0, 1]],
    [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.14225], [0, 0, 0, 1]]], dtype=float)
GLIST = np.array([np.diag([0.010267, 0.010267, 0.00666, 3.7, 3.7, 3.7]),
                  np.diag([0.22689, 0.22689, 0.0151074, 8.393, 8.393, 8.393]),
                  np.diag([0.0494433, 0.0494433, 0.004095, 2.275, 2.275, 2.275])])
SLIST = np.array([[1, 0, 1, 0, 1, 0], [0, 1, 0, -0.089, 0, 0], [0, 1, 0, -0.089, 0, 0.425]],
                 dtype=float).T
Q3, QD3, QDD3 = np.array([0.1, 0.1, 0.1]), np.array([0.1, 0.2, 0.3]), np.array([2, 1.5, 1.0])
TAU3 = np.array([0.5, 0.6, 0.7])
G3 = np.array([0, 0, -9.8])
FTIP = np.ones(6)


def _composed(Mlist):
    """``link_frames`` (``M_01, M_01 M_12, ...``) and the tool's home pose ``M``."""
    frames, X = [], np.eye(4)
    for Mi in Mlist:
        X = X @ Mi
        frames.append(X)
    return np.array(frames[:-1]), frames[-1]


GEAR3 = [np.sqrt(2.0), 1.0, 1.0]


def _ur3(gravity=G3):
    frames, M = _composed(MLIST)
    return kd.Robot.from_screws(SLIST, M, GLIST, link_frames=frames, gravity=gravity,
                                gear=GEAR3)


def test_fkinspace_and_fkinbody_documented():
    r = kd.Robot.from_screws(S_FK, M_FK)
    assert r.kind_string == "RPH" and r.joints[2].pitch == pytest.approx(0.1)
    _close(kd.fk(r, Q_FK), T_FK, "documented FKinSpace", 1e-8)
    _close(kd.fk(r, Q_FK), mr.FKinSpace(M_FK, S_FK, Q_FK), "FKinSpace")
    b = kd.Robot.from_screws(B_FK, M_FK, frame="body")
    assert b.kind_string == "RPH"
    _close(kd.fk(b, Q_FK), T_FK, "documented FKinBody", 1e-8)
    _close(kd.fk(b, Q_FK), mr.FKinBody(M_FK, B_FK, Q_FK), "FKinBody")


def test_jacobianspace_and_jacobianbody_documented():
    """Four helical joints (every column has a pitch). With ``M`` the identity the body
    and space screws coincide at home."""
    r = kd.Robot.from_screws(S_J, np.eye(4))
    assert r.kind_string == "HHHH"
    p = kd.fk(r, Q_J)[:3, 3]
    _close(kd.jacobian(r, Q_J), _moved(JS_DOC, p), "documented JacobianSpace", 1e-8)
    _close(kd.jacobian(r, Q_J), _moved(mr.JacobianSpace(S_J, Q_J), p), "JacobianSpace")
    b = kd.Robot.from_screws(S_J, np.eye(4), frame="body")
    _close(kd.jacobian(b, Q_J, "local"), _body(JB_DOC), "documented JacobianBody", 1e-8)
    _close(kd.jacobian(b, Q_J, "local"), _body(mr.JacobianBody(S_J, Q_J)), "JacobianBody")


@pytest.mark.parametrize("frame", ["space", "body"])
def test_ikinspace_and_ikinbody_documented(frame):
    """The documented target (z rounded to 1.6858) is reachable only to MR's tolerances
    (0.01 rad, 0.001 m: the helical joint ties z to the rotation); kinedyn meets it within
    them too, and meets the exact target FKinSpace(M, S, (pi/2, 3, pi)) to 1e-9, recovering
    those joint values from MR's first guess."""
    T = np.array([[0, 1, 0, -5], [1, 0, 0, 4], [0, 0, -1, 1.6858], [0, 0, 0, 1]])
    q0 = np.array([1.5, 2.5, 3])
    if frame == "space":
        r = kd.Robot.from_screws(S_FK, M_FK)
        q_mr, ok = mr.IKinSpace(S_FK, M_FK, T, q0, 0.01, 0.001)
        doc = np.array([1.57073783, 2.99966384, 3.1415342])
    else:
        r = kd.Robot.from_screws(B_FK, M_FK, frame="body")
        q_mr, ok = mr.IKinBody(B_FK, M_FK, T, q0, 0.01, 0.001)
        doc = np.array([1.57073819, 2.999667, 3.14153913])
    assert ok
    _close(q_mr, doc, "documented IK", 1e-8)
    res = kd.ik(r, T, q0, tol=1e-3, restarts=0)
    assert res.success, res.message
    assert np.max(np.abs(res.q - q_mr)) < 1e-3
    exact = mr.FKinSpace(M_FK, S_FK, Q_FK)
    res = kd.ik(r, exact, q0, restarts=0)
    assert res.success, res.message
    _close(kd.fk(r, res.q), exact, "IK pose", TOL)
    _close(res.q, Q_FK, "IK joints", TOL)


def test_dynamics_documented():
    """InverseDynamics (with Ftip), MassMatrix, VelQuadraticForces, GravityForces,
    EndEffectorForces and ForwardDynamics (with Ftip) of the documented 3-link robot."""
    r = _ur3()
    # Ftip is the wrench the tool applies, [m; f] in the tool frame: J_b^T Ftip
    tip = kd.jacobian(r, Q3, "local").T @ _wrench(FTIP)
    _close(tip, [1.40954608, 1.85771497, 1.392409], "documented EndEffectorForces", 1e-8)
    tau = kd.rnea(r, Q3, QD3, QDD3) + tip
    _close(tau, [74.69616155, -33.06766016, -3.23057314], "documented InverseDynamics", 1e-8)
    _close(tau, mr.InverseDynamics(Q3, QD3, QDD3, G3, FTIP, MLIST, GLIST, SLIST),
           "InverseDynamics")
    M = kd.mass_matrix(r, Q3)
    doc = np.array([[2.25433380e+01, -3.07146754e-01, -7.18426391e-03],
                    [-3.07146754e-01, 1.96850717e+00, 4.32157368e-01],
                    [-7.18426391e-03, 4.32157368e-01, 1.91630858e-01]])
    _close(M, doc, "documented MassMatrix", 1e-8)
    _close(M, mr.MassMatrix(Q3, MLIST, GLIST, SLIST), "MassMatrix")
    c = kd.coriolis_matrix(r, Q3, QD3) @ QD3
    _close(c, [0.26453118, -0.05505157, -0.00689132], "documented VelQuadraticForces", 1e-8)
    _close(c, mr.VelQuadraticForces(Q3, QD3, MLIST, GLIST, SLIST), "VelQuadraticForces")
    g = kd.gravity_vector(r, Q3)
    _close(g, [28.40331262, -37.64094817, -5.4415892], "documented GravityForces", 1e-8)
    _close(g, mr.GravityForces(Q3, G3, MLIST, GLIST, SLIST), "GravityForces")
    qdd = kd.forward_dynamics(r, Q3, QD3, TAU3 - tip)
    _close(qdd, [-0.97392907, 25.58466784, -32.91499212], "documented ForwardDynamics", 1e-8)
    _close(qdd, mr.ForwardDynamics(Q3, QD3, TAU3, G3, FTIP, MLIST, GLIST, SLIST),
           "ForwardDynamics")


# --- random helical chains against Modern Robotics -----------------------------------------

def _rot(rng):
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _pose(rng, scale=0.4):
    X = np.eye(4)
    X[:3, :3] = _rot(rng)
    X[:3, 3] = rng.uniform(-scale, scale, 3)
    return X


def _unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def random_chain(rng, n, kinds="RPH", com_frames=True, geared=False):
    """``(Slist, Mlist, Glist, kinds, gear)`` of a random chain: joint ``i``'s axis passes
    near link ``i``'s home frame, helical pitches in [-0.3, 0.3] m/rad; the inertias at
    centre-of-mass frames (``com_frames``) or about a frame off the centre of mass; with
    ``geared``, each screw scaled by a random gear ratio in [0.5, 3]."""
    frames, X = [], np.eye(4)
    for _ in range(n):
        X = X @ _pose(rng)
        frames.append(X)
    M = X @ _pose(rng)
    S, chosen = np.zeros((6, n)), []
    for i in range(n):
        kind = kinds[rng.integers(len(kinds))] if len(kinds) > 1 else kinds
        chosen.append(kind)
        w = _unit(rng)
        if kind == "P":
            S[3:, i] = w
            continue
        point = frames[i][:3, 3] + rng.uniform(-0.1, 0.1, 3)
        h = rng.uniform(-0.3, 0.3) if kind == "H" else 0.0
        S[:3, i] = w
        S[3:, i] = -np.cross(w, point) + h * w
    G = []
    for _ in range(n):
        m = rng.uniform(0.5, 3.0)
        a, b, c = rng.uniform(0.05, 0.4, 3)
        R = _rot(rng)
        Ic = R @ np.diag(m / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])) @ R.T
        Gi = np.zeros((6, 6))
        Gi[3:, 3:] = m * np.eye(3)
        if com_frames:
            Gi[:3, :3] = Ic
        else:  # the frame off the centre of mass c: [[I_c + m [c]^T [c], m [c]], ...]
            cc = rng.uniform(-0.2, 0.2, 3)
            C = np.array([[0, -cc[2], cc[1]], [cc[2], 0, -cc[0]], [-cc[1], cc[0], 0]])
            Gi[:3, :3] = Ic + m * C.T @ C
            Gi[:3, 3:] = m * C
            Gi[3:, :3] = m * C.T
        G.append(Gi)
    Mlist = [frames[0]] + [np.linalg.inv(frames[i - 1]) @ frames[i] for i in range(1, n)]
    Mlist.append(np.linalg.inv(frames[-1]) @ M)
    gear = rng.uniform(0.5, 3.0, n) if geared else np.ones(n)
    return S * gear, np.array(Mlist), np.array(G), "".join(chosen), gear


def _from_mr(S, Mlist, G, gravity, frame="space", gear=None):
    frames, M = _composed(Mlist)
    if frame == "body":
        S = mr.Adjoint(mr.TransInv(M)) @ S
    return kd.Robot.from_screws(S, M, G, link_frames=frames, gravity=gravity, frame=frame,
                                gear=gear)


@pytest.mark.parametrize("seed", range(8))
def test_random_helical_chains_equal_modern_robotics(seed):
    """MR's functions take any screw: with a pitch (helical), and scaled (a gear ratio)."""
    rng = np.random.default_rng(100 + seed)
    n = 2 + seed % 5
    S, Mlist, G, kinds, gear = random_chain(rng, n, "RPHH", com_frames=seed % 2 == 0,
                                            geared=seed >= 4)
    g = rng.normal(size=3) * 5
    frame = "body" if seed % 3 == 2 else "space"
    r = _from_mr(S, Mlist, G, g, frame, gear)
    assert [j.gear for j in r.joints] == pytest.approx(gear, rel=1e-15)
    assert r.kind_string == kinds
    M = _composed(Mlist)[1]
    B = mr.Adjoint(mr.TransInv(M)) @ S
    for _ in range(4):
        q, qd, qdd, tau = rng.uniform(-2, 2, (4, n))
        T = mr.FKinSpace(M, S, q)
        _close(kd.fk(r, q), T, "FKinSpace")
        _close(kd.fk(r, q), mr.FKinBody(M, B, q), "FKinBody")
        _close(kd.jacobian(r, q), _moved(mr.JacobianSpace(S, q), T[:3, 3]), "JacobianSpace")
        _close(kd.jacobian(r, q, "local"), _body(mr.JacobianBody(B, q)), "JacobianBody")
        F = rng.normal(size=6)
        tip = kd.jacobian(r, q, "local").T @ _wrench(F)
        _close(kd.rnea(r, q, qd, qdd) + tip,
               mr.InverseDynamics(q, qd, qdd, g, F, Mlist, G, S), "InverseDynamics")
        _close(kd.mass_matrix(r, q), mr.MassMatrix(q, Mlist, G, S), "MassMatrix")
        _close(kd.coriolis_matrix(r, q, qd) @ qd, mr.VelQuadraticForces(q, qd, Mlist, G, S),
               "VelQuadraticForces")
        _close(kd.gravity_vector(r, q), mr.GravityForces(q, g, Mlist, G, S), "GravityForces")
        _close(kd.forward_dynamics(r, q, qd, tau - tip),
               mr.ForwardDynamics(q, qd, tau, g, F, Mlist, G, S), "ForwardDynamics")


# --- identities on random helical chains ---------------------------------------------------

def _helical(seed, n=4, kinds="HHRP", geared=False):
    rng = np.random.default_rng(seed)
    S, Mlist, G, _, gear = random_chain(rng, n, kinds, com_frames=seed % 2 == 1,
                                        geared=geared)
    return _from_mr(S, Mlist, G, rng.normal(size=3) * 5, gear=gear), rng


def _fd(f, x, h=1e-6):
    cols = []
    for k in range(len(x)):
        e = np.zeros(len(x))
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_helical_identities(seed):
    r, rng = _helical(seed, geared=seed == 4)
    assert "H" in r.kind_string
    n = r.n
    for _ in range(3):
        q, qd, qdd = rng.uniform(-2, 2, (3, n))
        M, C, g = kd.mass_matrix(r, q), kd.coriolis_matrix(r, q, qd), kd.gravity_vector(r, q)
        tau = kd.rnea(r, q, qd, qdd)
        _close(tau, M @ qdd + C @ qd + g, "RNEA = M qdd + C qd + g", 1e-11)
        _close(kd.forward_dynamics(r, q, qd, tau), qdd, "ABA inverts RNEA", 1e-10)
        Mdot = _fd(lambda t: kd.mass_matrix(r, q + t[0] * qd), np.zeros(1))[..., 0]
        N = Mdot - 2 * C
        _close(N + N.T, np.zeros((n, n)), "Mdot - 2C skew", 1e-7)
        _close(kd.mass_matrix_dot(r, q, qd), Mdot, "mass_matrix_dot", 1e-7)
        Y = kd.regressor(r, q, qd, qdd)
        _close(Y @ r.inertial_parameters(), tau, "Y theta = tau", 1e-11)
        # the Jacobian against finite differences of fk (position, and rotation by R^T dR)
        Jn = kd.jacobian(r, q)
        dp = _fd(lambda x: kd.fk(r, x)[:3, 3], q)
        _close(Jn[:3], dp, "J linear vs fk", 1e-7)
        R = kd.fk(r, q)[:3, :3]
        dR = _fd(lambda x: kd.fk(r, x)[:3, :3].ravel(), q).reshape(3, 3, n)
        W = np.einsum("ijk,lj->ilk", dR, R)  # dR R^T = [w]
        _close(Jn[3:], np.stack([W[2, 1], W[0, 2], W[1, 0]]), "J angular vs fk", 1e-7)
        # J_dot qd against the derivative of J along qd
        Jd = _fd(lambda t: kd.jacobian(r, q + t[0] * qd), np.zeros(1))[..., 0]
        _close(kd.jacobian_dot_qd(r, q, qd), Jd @ qd, "J_dot qd", 1e-7)
        # energies: K = 1/2 qd^T M qd, and dP/dq = g
        _close(kd.kinetic_energy(r, q, qd), 0.5 * qd @ M @ qd, "kinetic energy", 1e-11)
        _close(_fd(lambda x: np.atleast_1d(kd.potential_energy(r, x)), q)[0], g, "dP/dq = g",
               1e-7)
        # the derivatives of RNEA and ABA against finite differences
        d = kd.rnea_derivatives(r, q, qd, qdd)
        _close(d.dtau_dq, _fd(lambda x: kd.rnea(r, x, qd, qdd), q), "dtau/dq", 1e-6)
        _close(d.dtau_dqd, _fd(lambda x: kd.rnea(r, q, x, qdd), qd), "dtau/dqd", 1e-6)
        fd = kd.forward_dynamics_derivatives(r, q, qd, tau)
        _close(fd.dqdd_dq, _fd(lambda x: kd.forward_dynamics(r, x, qd, tau), q),
               "dqdd/dq", 1e-6)
        _close(kd.gravity_jacobian(r, q), _fd(lambda x: kd.gravity_vector(r, x), q),
               "dg/dq", 1e-6)
    # batched twins go through the same kernels
    Q = rng.uniform(-2, 2, (5, n))
    _close(kd.mass_matrix(r, Q)[3], kd.mass_matrix(r, Q[3]), "batched M", 1e-14)


def test_helical_ik_converges_off_the_home_pose():
    r, rng = _helical(7, n=6, kinds="HHHRRR")
    q = rng.uniform(-1, 1, 6)
    res = kd.ik(r, kd.fk(r, q), q + 0.05, restarts=0)
    assert res.success, res.message
    _close(kd.fk(r, res.q), kd.fk(r, q), "IK pose")


def test_helical_joint_is_not_wrapped_by_ik():
    """A helical joint without limits is not periodic (its slide grows with q): IK must not
    wrap it into [-pi, pi) as it wraps a revolute joint."""
    S = np.array([[0, 0, 1, 0, 0, 0.2]], dtype=float).T  # about z, 0.2 m/rad
    r = kd.Robot.from_screws(S, np.eye(4))
    target = kd.fk(r, [4.0])
    res = kd.ik(r, target, [3.9], restarts=0)
    assert res.success and res.q[0] == pytest.approx(4.0, abs=1e-9)


@pytest.mark.slow
def test_generated_code_and_simulation_on_a_helical_chain():
    """One chain with helical, revolute, prismatic and geared joints (each generated loop
    costs tens of seconds of compilation on a cold cache)."""
    from kinedyn.control import _codegen
    from kinedyn.dynamics import _kernels as DK

    r, rng = _helical(11, geared=True)
    assert "H" in r.kind_string and np.any(compiled(r).J[:, C_GEAR] != 1.0)
    c = compiled(r)
    gen = _codegen.dynamics_kernels(c.J, c.G, 0)
    n = r.n
    for _ in range(3):
        q, qd, tau = rng.uniform(-2, 2, (3, n))
        a, b = np.empty(n), np.empty(n)
        assert gen.aba(c.J, c.G, q, qd, tau, 0, a) == 0
        DK.aba_ws(c.J, c.G, q, qd, tau, 0, b, c.work)
        _close(a, b, "generated aba", 1e-11)
        gen.rnea(c.J, c.G, q, qd, tau, 0, a)
        _close(a, kd.rnea(r, q, qd, tau), "generated rnea", 1e-11)
        gen.gravity(c.J, c.G, q, 0, a)
        _close(a, kd.gravity_vector(r, q), "generated gravity", 1e-11)
        e = np.empty(1)
        gen.kinetic(c.J, c.G, q, qd, 0, e)
        _close(e[0], kd.kinetic_energy(r, q, qd), "generated kinetic", 1e-11)
        gen.potential(c.J, c.G, q, 0, e)
        _close(e[0], kd.potential_energy(r, q), "generated potential", 1e-11)
    # a free run conserves energy, and the compiled loop agrees with the generic one
    t = np.linspace(0.0, 0.5, 6)
    q0, qd0 = rng.uniform(-1, 1, (2, n))
    run = kd.simulate(r, q0, qd0, t, rtol=1e-10, atol=1e-12)
    E = kd.kinetic_energy(r, run.q, run.qd) + kd.potential_energy(r, run.q)
    assert np.max(np.abs(E - E[0])) < 1e-6 * max(1.0, abs(E[0]))
    # the generated loop agrees with the generic one, under a law whose model shares the
    # plant's cos and sin (PD + gravity)
    from kinedyn.control import PDGravity

    law = PDGravity(r, 20.0 * np.ones(n), 5.0 * np.ones(n), np.zeros(n))
    a = kd.simulate(r, q0, qd0, t, law, method="rk4", substeps=50)
    b = kd.simulate(r, q0, qd0, t, law, method="rk4", substeps=50, codegen=True)
    _close(b.q, a.q, "codegen PD + gravity", 1e-10)


def test_symbolic_model_of_a_helical_chain():
    r, rng = _helical(5, n=3, kinds="HRP")
    dyn = kd.symbolic.derive(r)
    args = list(dyn.q) + list(dyn.qd)
    fM, fC, fg = (sp.lambdify(args, X, "numpy") for X in (dyn.M, dyn.C, dyn.g))
    fT = sp.lambdify(list(dyn.q), kd.symbolic.fk(r), "numpy")
    fJ = sp.lambdify(list(dyn.q), kd.symbolic.jacobian(r), "numpy")
    num = dyn.to_numeric()
    for _ in range(3):
        q, qd = rng.uniform(-2, 2, (2, 3))
        _close(np.array(fM(*q, *qd), float), kd.mass_matrix(r, q), "symbolic M", 1e-10)
        _close(np.array(fC(*q, *qd), float), kd.coriolis_matrix(r, q, qd), "symbolic C",
               1e-10)
        _close(np.array(fg(*q, *qd), float).ravel(), kd.gravity_vector(r, q), "symbolic g",
               1e-10)
        _close(num.mass_matrix(q), kd.mass_matrix(r, q), "generated symbolic M", 1e-10)
        _close(np.array(fT(*q), float), kd.fk(r, q), "symbolic fk", 1e-10)
        _close(np.array(fJ(*q), float), kd.jacobian(r, q), "symbolic J", 1e-10)


# --- the model -----------------------------------------------------------------------------

def test_screws_become_joints_of_the_right_kind_and_frames():
    r = _ur3()
    assert r.kind_string == "RRR" and r.n == 3
    assert [l.mass for l in r.links] == [3.7, 8.393, 2.275]
    # the links' frames are the centre-of-mass frames: fk of the links at home = Mlist composed
    frames, M = _composed(MLIST)
    P = kd.link_poses(r, np.zeros(3))
    _close(P[1:], frames, "link frames")
    _close(kd.fk(r, np.zeros(3)), M, "home pose")
    assert "H" in repr(kd.Robot.from_screws(S_FK, M_FK))
    # a pickled helical robot keeps its pitch
    import pickle

    h = pickle.loads(pickle.dumps(kd.Robot.from_screws(S_FK, M_FK)))
    assert h.joints[2].kind == "helical" and h.joints[2].pitch == pytest.approx(0.1)


def test_body_screws_give_the_space_robot():
    frames, M = _composed(MLIST)
    B = mr.Adjoint(mr.TransInv(M)) @ SLIST
    rb = kd.Robot.from_screws(B, M, GLIST, link_frames=frames, frame="body", gravity=G3,
                              gear=GEAR3)
    rs = _ur3()
    q = np.array([0.3, -0.7, 1.1])
    _close(kd.fk(rb, q), kd.fk(rs, q), "fk")
    _close(kd.rnea(rb, q, QD3, QDD3), kd.rnea(rs, q, QD3, QDD3), "rnea")


def test_geared_joints():
    """A gear is explicit: the column must have the stated norm; the joint moves gear * q;
    what does not model gears says so."""
    frames, M = _composed(MLIST)
    with pytest.raises(kd.ModelError, match=r"joint 'joint1'.*norm of gear\[0\] = 2.*"
                                            r"\|w\| = 1.414"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=frames, gear=[2.0, 1.0, 1.0])
    with pytest.raises(kd.ArgumentError, match="gear ratios must be finite and > 0"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=frames, gear=[0.0, 1.0, 1.0])
    with pytest.raises(kd.ShapeError, match="gear"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=frames, gear=[1.0])
    r = _ur3()
    assert r.joints[0].gear == pytest.approx(np.sqrt(2.0)) and r.joints[0].kind == "revolute"
    # one unit of q turns joint 1 by sqrt(2) rad about its unit axis (1, 0, 1)/sqrt(2)
    R = kd.fk(r, [1.0, 0, 0])[:3, :3] @ kd.fk(r, [0.0, 0, 0])[:3, :3].T
    assert np.arccos((np.trace(R) - 1) / 2) == pytest.approx(np.sqrt(2.0))
    # numerical IK wraps a geared joint by its own turn, 2 pi / gear
    target = kd.fk(r, [3.0, 0.3, -0.4])
    res = kd.ik(r, target, [3.05, 0.3, -0.4], restarts=0)
    assert res.success
    _close(kd.fk(r, res.q), target, "geared IK")
    assert abs(res.q[0]) <= np.pi / np.sqrt(2.0) + 1e-12
    assert res.q[0] == pytest.approx(3.0 - 2 * np.pi / np.sqrt(2.0), abs=1e-9)
    with pytest.raises(kd.ModelError, match="gear ratio"):
        kd.symbolic.derive(r)
    with pytest.raises(kd.ModelError, match="gear must be finite and > 0"):
        kd.Joint("j", "revolute", np.eye(4), [0, 0, 1], gear=-1.0)
    with pytest.raises(kd.ArgumentError, match="rigorous bounds need"):
        kd.certify(r, method="bound")
    with pytest.raises(kd.ModelError, match="geared joints"):
        kd.ik_analytic(r, target)


def test_joint_pitch_validation():
    X = np.eye(4)
    with pytest.raises(kd.ModelError, match="revolute joint has no pitch"):
        kd.Joint("j", "revolute", X, [0, 0, 1], pitch=0.1)
    with pytest.raises(kd.ModelError, match="pitch must be finite"):
        kd.Joint("j", "helical", X, [0, 0, 1], pitch=np.inf)
    with pytest.raises(kd.ModelError, match="pitch is not a number"):
        kd.Joint("j", "helical", X, [0, 0, 1], pitch="0.1")
    with pytest.raises(kd.ModelError, match="helical joint: Robot.from_screws"):
        kd.Robot.from_dh([dict(a=1.0, kind="helical")])


# --- error paths ---------------------------------------------------------------------------

def test_non_unit_axes_are_errors_not_normalised():
    bad = S_FK.copy()
    bad[:, 0] *= 2.0  # a revolute axis of length 2: a gear ratio in disguise
    with pytest.raises(kd.ModelError, match=r"joint 'joint1' \(column 0 of S\).*unit w.*"
                                            r"\|w\| = 2"):
        kd.Robot.from_screws(bad, M_FK)
    bad = S_FK.copy()
    bad[:, 1] *= 0.5  # a prismatic direction of length 0.5
    with pytest.raises(kd.ModelError, match=r"joint 'joint2'.*prismatic.*unit v"):
        kd.Robot.from_screws(bad, M_FK)
    almost = S_FK.copy()
    almost[:3, 0] = [0, 0, 0.7071]
    with pytest.raises(kd.ModelError, match="does not normalise"):
        kd.Robot.from_screws(almost, M_FK)


def test_bad_shapes():
    with pytest.raises(kd.ShapeError, match=r"S.*\(6, n\)"):
        kd.Robot.from_screws(S_FK.T, M_FK)
    with pytest.raises(kd.ShapeError, match=r"S.*\(6, n\)"):
        kd.Robot.from_screws(np.zeros((6, 0)), M_FK)
    with pytest.raises(kd.ShapeError, match=r"M.*\(4, 4\)"):
        kd.Robot.from_screws(S_FK, M_FK[:3])
    with pytest.raises(kd.ModelError, match="M.*not a rigid transform"):
        kd.Robot.from_screws(S_FK, 2 * M_FK)
    with pytest.raises(kd.ModelError, match="non-finite"):
        kd.Robot.from_screws(np.full((6, 1), np.nan), M_FK)
    frames, M = _composed(MLIST)
    with pytest.raises(kd.ShapeError, match=r"G.*\(3, 6, 6\)"):
        kd.Robot.from_screws(SLIST, M, GLIST[:2], link_frames=frames)
    with pytest.raises(kd.ShapeError, match=r"joint_names"):
        kd.Robot.from_screws(SLIST, M, joint_names=["a", "b"])
    with pytest.raises(kd.ShapeError, match=r"lower"):
        kd.Robot.from_screws(SLIST, M, lower=[0.0])
    with pytest.raises(kd.ArgumentError, match="frame.*'space' or 'body'"):
        kd.Robot.from_screws(SLIST, M, frame="world")
    with pytest.raises(kd.ArgumentError, match="S must be"):
        kd.Robot.from_screws("screws", M)


def test_link_frames_count_and_validity():
    frames, M = _composed(MLIST)
    with pytest.raises(kd.ShapeError, match=r"link_frames.*\(3, 4, 4\).*belongs to M"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=MLIST)  # Mlist has n + 1
    with pytest.raises(kd.ShapeError, match=r"link_frames.*\(3, 4, 4\)"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=frames[:2])
    skewed = frames.copy()
    skewed[1, :3, :3] *= 1.1
    with pytest.raises(kd.ModelError, match=r"link_frames\[1\].*not a rigid transform"):
        kd.Robot.from_screws(SLIST, M, GLIST, link_frames=skewed)
    with pytest.raises(kd.ArgumentError, match="G needs the frames"):
        kd.Robot.from_screws(SLIST, M, GLIST)


def test_g_must_be_a_spatial_inertia():
    frames, M = _composed(MLIST)

    def build(G):
        return kd.Robot.from_screws(SLIST, M, G, link_frames=frames, gear=GEAR3)

    G = GLIST.copy()
    G[1, 3, 3] = 1.0  # the mass block is not m * identity
    with pytest.raises(kd.ModelError, match=r"G\[1\] \(link 'link2'\).*m \* identity"):
        build(G)
    G = GLIST.copy()
    G[0, 0, 4] = 0.3  # asymmetric
    with pytest.raises(kd.ModelError, match=r"G\[0\].*not symmetric"):
        build(G)
    G = GLIST.copy()
    G[2, 0, 3] = G[2, 3, 0] = 0.5  # a first-moment block that is not m [c]
    with pytest.raises(kd.ModelError, match=r"G\[2\].*skew-symmetric"):
        build(G)
    G = GLIST.copy()
    G[0, :3, :3] = np.diag([1.0, 1.0, 3.0])  # no rigid body: I1 + I2 < I3
    with pytest.raises(kd.ModelError, match="triangle inequality"):
        build(G)
    G = GLIST.copy()
    G[0, 3:, 3:] = -np.eye(3)
    with pytest.raises(kd.ModelError, match="m >= 0"):
        build(G)
    G = GLIST.copy()
    G[0, 3:, 3:] = 0.0  # massless with a first moment
    G[0, :3, 3:] = [[0, -1, 0], [1, 0, 0], [0, 0, 0]]
    G[0, 3:, :3] = G[0, :3, 3:].T
    with pytest.raises(kd.ModelError, match="zero mass"):
        build(G)


def test_a_plant_of_another_pitch_is_another_model():
    from kinedyn.control.controllers import model_difference

    a = kd.Robot.from_screws(S_FK, M_FK)
    S = S_FK.copy()
    S[5, 2] = -0.2  # pitch 0.2 instead of 0.1
    b = kd.Robot.from_screws(S, M_FK)
    assert model_difference(a, b) == "joint 'joint3' pitch: 0.1 vs 0.2"
    assert model_difference(a, kd.Robot.from_screws(S_FK, M_FK)) == ""


def test_helical_joints_where_kinds_are_read_outside_the_kernels():
    """A helical joint turns and slides: not planar (the plots' 2-D view), not periodic
    (the certificates need limits for it, and say which kind it is)."""
    from kinedyn.plot.figures import _is_planar

    r = kd.Robot.from_screws(np.array([[0, 0, 1, 0, 0, 0.1]], dtype=float).T, np.eye(4))
    assert not _is_planar(r, kd.link_poses(r, np.zeros(1)))
    flat = kd.Robot.from_screws(np.array([[0, 0, 1, 0, 0, 0]], dtype=float).T, np.eye(4))
    assert _is_planar(flat, kd.link_poses(flat, np.zeros(1)))
    with pytest.raises(kd.ModelError, match="'joint1' is helical with no finite limits"):
        kd.certify(r)


def test_the_table_shows_pitch_and_gear():
    text = str(_ur3())
    assert "revolute gear 1.41421" in text
    assert "helical 0.1 m/rad" in str(kd.Robot.from_screws(S_FK, M_FK))


def test_the_printed_table_shows_where_an_axis_passes():
    # A screw axis off its frame's origin: the table must say where it passes, or a reader
    # would take joint1 to turn about the base's own z axis.
    S = np.array([[0, 0, 1, 4, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, -1, -6, 0, -0.1]]).T
    M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1]], dtype=float)
    text = str(kd.Robot.from_screws(S, M))
    assert "through [m]" in text
    row1 = next(line for line in text.splitlines() if line.strip().startswith("joint1"))
    assert "(0, 4, 0)" in row1
    row3 = next(line for line in text.splitlines() if line.strip().startswith("joint3"))
    assert "(0, 6, 0)" in row3
    # axes through their frames' origins (URDF): no such column
    assert "through" not in str(kd.models.load("planar2r"))
