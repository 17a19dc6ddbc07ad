"""Random test robots: URDF texts and directly built :class:`kinedyn.Robot` chains.

Import them from any test (``from random_robots import random_urdf, random_robot``); the
tests directory is on ``sys.path`` under pytest.

- :func:`random_urdf` writes a URDF with everything the parser must get right: random
  (unit or axis-aligned, sometimes negative) axes, rpy origins, revolute, continuous and
  prismatic joints, fixed joints before, between and after the moving ones, rotated inertial
  frames with physically consistent inertias, massless frames, a moving branch off the
  chain, a fixed sensor and a pair of fingers (one a mimic) beyond the tip. The chain's end
  effector is always the link called :data:`TIP` (pass ``tip=TIP``); with branches on, the
  fingers make it the parser's default tip too.
- :func:`random_robot` builds a chain from Joint and Link directly, with what a URDF cannot
  express: revolute axes off the link origin (``point != 0``), a random tool and gravity.
- :func:`robots` and :func:`urdfs` are hypothesis strategies over both.

Every inertia is that of a solid box of random size turned by a random rotation, so it is
positive definite and obeys the triangle inequality by construction.
"""
from __future__ import annotations

import numpy as np

import kinedyn as kd
from kinedyn.spatial import exp_so3, rpy_to_matrix

__all__ = ["TIP", "random_urdf", "random_robot", "random_rotation", "random_inertia",
           "robots", "urdfs"]

TIP = "tip"


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation ``(3, 3)``."""
    q = rng.normal(size=4)
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """Inertia ``(3, 3)`` [kg m^2] about the COM of a ``mass`` [kg] box, randomly turned."""
    a, b, c = rng.uniform(0.02, 0.4, size=3)
    moments = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = random_rotation(rng)
    return R @ np.diag(moments) @ R.T


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _axis(rng: np.random.Generator) -> np.ndarray:
    """A unit axis: random, or (a third of the time) +-x, +-y, +-z, which Pinocchio treats
    as special joint types."""
    if rng.random() < 1 / 3:
        e = np.zeros(3)
        e[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return e
    return _unit(rng)


# -- URDF text --------------------------------------------------------------------------------
def _f(*xs: float) -> str:
    return " ".join("%.17g" % float(x) for x in xs)


def _origin(rng: np.random.Generator, scale: float = 0.3) -> str:
    return (f'<origin xyz="{_f(*rng.uniform(-scale, scale, 3))}" '
            f'rpy="{_f(*rng.uniform(-np.pi, np.pi, 3))}"/>')


def _link_xml(rng: np.random.Generator, name: str, massless: bool = False) -> str:
    if massless:
        return f'  <link name="{name}"/>\n'
    m = rng.uniform(0.2, 5.0)
    I = random_inertia(rng, m)
    return (f'  <link name="{name}">\n    <inertial>\n      {_origin(rng, 0.2)}\n'
            f'      <mass value="{_f(m)}"/>\n'
            f'      <inertia ixx="{_f(I[0, 0])}" ixy="{_f(I[0, 1])}" ixz="{_f(I[0, 2])}" '
            f'iyy="{_f(I[1, 1])}" iyz="{_f(I[1, 2])}" izz="{_f(I[2, 2])}"/>\n'
            f'    </inertial>\n  </link>\n')


def _joint_xml(rng: np.random.Generator, name: str, kind: str, parent: str, child: str,
               extra: str = "") -> str:
    body = f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n    {_origin(rng)}\n'
    if kind != "fixed":
        body += f'    <axis xyz="{_f(*_axis(rng))}"/>\n'
        body += (f'    <dynamics damping="{_f(rng.uniform(0, 1))}" '
                 f'friction="{_f(rng.uniform(0, 1))}"/>\n')
    if kind == "revolute":
        lo, hi = -rng.uniform(0.5, 3.0), rng.uniform(0.5, 3.0)
        body += f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="50" velocity="2"/>\n'
    elif kind == "prismatic":
        lo, hi = -rng.uniform(0.1, 0.5), rng.uniform(0.1, 0.5)
        body += f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="100" velocity="1"/>\n'
    return f'  <joint name="{name}" type="{kind}">\n{body}{extra}  </joint>\n'


def random_urdf(rng: np.random.Generator, n: int, *, prismatic: bool = True,
                fixed: bool = True, branches: bool = True) -> str:
    """The text of a random URDF whose chain from the root ``base`` to :data:`TIP` has
    ``n`` moving joints ``j1 .. jn``. Their child links are ``link1 .. link{n}`` when
    ``fixed`` (then ``TIP`` is a massless frame fixed after ``link{n}``), else ``link1 ..
    link{n-1}`` and ``TIP``.

    Args:
        rng: the random generator.
        n: number of moving joints on the chain (>= 1).
        prismatic: allow prismatic joints on the chain (each joint is revolute, continuous or
            prismatic with equal odds); otherwise revolute or continuous.
        fixed: add fixed joints: a massive ``mount`` between ``base`` and ``j1``, a fixed
            link after some moving links (sometimes massless), and after ``jn`` a massive
            ``flange`` then the massless ``tip``, plus a fixed ``sensor`` on a chain link.
        branches: add a moving branch (``b1`` to ``branch_link``) off a middle link when
            ``n >= 3``, and two prismatic fingers on the tip (``finger_r`` mimics
            ``finger_l``); they are lumped, their joints locked at zero.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    kinds = ["revolute", "continuous"] + (["prismatic"] if prismatic else [])
    parts = ['<?xml version="1.0"?>\n<robot name="random_urdf">\n',
             _link_xml(rng, "base")]
    parent = "base"
    if fixed:
        parts += [_link_xml(rng, "mount"), _joint_xml(rng, "mount_joint", "fixed", "base",
                                                      "mount")]
        parent = "mount"
    chain = []
    for i in range(1, n + 1):
        child = TIP if (i == n and not fixed) else f"link{i}"
        parts += [_link_xml(rng, child),
                  _joint_xml(rng, f"j{i}", str(rng.choice(kinds)), parent, child)]
        chain.append(child)
        parent = child
        if fixed and i < n and rng.random() < 0.5:
            mid = f"link{i}_fixed"
            parts += [_link_xml(rng, mid, massless=rng.random() < 0.3),
                      _joint_xml(rng, f"j{i}_fixed", "fixed", child, mid)]
            parent = mid
    if fixed:
        parts += [_link_xml(rng, "flange"), _joint_xml(rng, "flange_joint", "fixed", parent,
                                                       "flange"),
                  _link_xml(rng, TIP, massless=True), _joint_xml(rng, "tip_joint", "fixed",
                                                                 "flange", TIP)]
        host = chain[rng.integers(len(chain))]
        parts += [_link_xml(rng, "sensor"), _joint_xml(rng, "sensor_joint", "fixed", host,
                                                       "sensor")]
    if branches:
        if n >= 3:  # off a link with >= 2 moving joints below it, so TIP stays the default
            host = chain[rng.integers(n - 2)]
            parts += [_link_xml(rng, "branch_link"),
                      _joint_xml(rng, "b1", "revolute", host, "branch_link")]
            if fixed:
                parts += [_link_xml(rng, "branch_end"),
                          _joint_xml(rng, "b2", "fixed", "branch_link", "branch_end")]
        parts += [_link_xml(rng, "finger_l"),
                  _joint_xml(rng, "finger_l_joint", "prismatic", TIP, "finger_l"),
                  _link_xml(rng, "finger_r"),
                  _joint_xml(rng, "finger_r_joint", "prismatic", TIP, "finger_r",
                             '    <mimic joint="finger_l_joint" multiplier="1"/>\n')]
    parts.append("</robot>\n")
    return "".join(parts)


# -- robots built directly ------------------------------------------------------------------
def random_robot(rng: np.random.Generator, n: int, *, prismatic: bool = True) -> kd.Robot:
    """A random ``n``-joint :class:`kinedyn.Robot` built from Joint and Link.

    Random origins and unit axes; revolute axes through a random point off the link origin;
    each joint prismatic with probability 1/3 (when ``prismatic``); random limits; links with
    random mass [0.2, 5] kg, COM and box inertia; a random tool pose and gravity vector.
    """
    joints, links = [], []
    for i in range(n):
        X = np.eye(4)
        X[:3, :3] = rpy_to_matrix(rng.uniform(-np.pi, np.pi, 3))
        X[:3, 3] = rng.uniform(-0.4, 0.4, 3)
        kind = "prismatic" if prismatic and rng.random() < 1 / 3 else "revolute"
        point = rng.uniform(-0.3, 0.3, 3) if kind == "revolute" else np.zeros(3)
        lim = 0.5 if kind == "prismatic" else 3.0
        joints.append(kd.Joint(f"q{i + 1}", kind, X, _axis(rng), point,
                               lower=-lim, upper=lim, damping=rng.uniform(0, 1),
                               friction=rng.uniform(0, 1)))
        m = rng.uniform(0.2, 5.0)
        links.append(kd.Link(f"body{i + 1}", m, rng.uniform(-0.3, 0.3, 3),
                             random_inertia(rng, m)))
    tool = np.eye(4)
    tool[:3, :3] = exp_so3(rng.uniform(-2, 2, 3))
    tool[:3, 3] = rng.uniform(-0.2, 0.2, 3)
    gravity = 9.81 * _unit(rng)
    return kd.Robot(f"random{n}", tuple(joints), tuple(links), gravity=gravity, tool=tool)


# -- hypothesis strategies ------------------------------------------------------------------
def robots(min_n: int = 1, max_n: int = 7, prismatic: bool = True):
    """Hypothesis strategy of :func:`random_robot` chains with ``min_n..max_n`` joints."""
    from hypothesis import strategies as st

    return st.builds(lambda seed, n: random_robot(np.random.default_rng(seed), n,
                                                  prismatic=prismatic),
                     st.integers(0, 2**32 - 1), st.integers(min_n, max_n))


def urdfs(min_n: int = 1, max_n: int = 7, **options: bool):
    """Hypothesis strategy of ``(n, xml)`` pairs from :func:`random_urdf` (``options`` are
    its keyword flags)."""
    from hypothesis import strategies as st

    return st.builds(lambda seed, n: (n, random_urdf(np.random.default_rng(seed), n,
                                                     **options)),
                     st.integers(0, 2**32 - 1), st.integers(min_n, max_n))
