"""Code generated per robot: the scalar tape (its lines run against the expression in
floats), the generated ABA, RNEA, gravity and energies against the layer's kernels,
Pinocchio and SPEC.md's planar arm, and ``simulate(codegen=True)`` against the generic loop
for every law, with its cache and its errors. What the generated modules hold is read from
their compiled functions (options, the names they call), never from their source text."""
import dataclasses
import os
import sys

import numpy as np
import pinocchio as pin
import pytest
from conftest import PANDA_URDF, erd_urdf
from pin_oracle import pin_q, reduced_to, to_pinocchio
from random_robots import random_robot

import kinedyn as kd
from kinedyn import trajectory as tj
from kinedyn.compiled import compiled
from kinedyn.control import (
    PD,
    ComputedTorque,
    PDGravity,
    PDPlus,
    SlotineLi,
    _codegen,
    simulate,
)
from kinedyn.dynamics import _kernels as DK
from kinedyn.kernels import NONFINITE
from kinedyn.kernels.tape import Tape, dot, snap

ARM = kd.models.planar2r()
PUMA = kd.models.load("puma560")


# --- the tape ------------------------------------------------------------------------------

def test_tape_folds_constants_and_reuses_lines():
    tape = Tape()
    x, y = tape.input("q[0]"), tape.input("q[1]")
    assert 0.0 * x == 0.0 and 1.0 * x is x and x + 0.0 is x and x - 0.0 is x
    assert (-1.0 * x).neg is x and -(-x) is x and x - x == 0.0
    # constants meet on the tape (a robot's geometry in a sum of products): folded, no line
    before = tape.ops
    assert dot([2.0, 0.0, 1.5], [3.0, x, 0.0]) == 6.0 and tape.ops == before
    assert dot([0.5, 1.0], [4.0, y]).name == (2.0 + y).name and tape.ops == before + 1
    a, b = x * y, y * x  # commutes: one line
    assert a is b
    assert (x + (-y)).name == (x - y).name  # x + (-y) is x - y, reused
    before = tape.ops
    z = x * 2.5 + y
    assert tape.ops == before + 2
    live = tape.live([f"out[0] = {z.name}"])
    ns = {"q": [0.3, -0.7]}
    exec("\n".join(live), ns)  # noqa: S102 - the tape's own lines
    assert ns[z.name] == 0.3 * 2.5 - 0.7 and a.name not in ns  # x*y, dead, is not computed
    with pytest.raises(ValueError, match="constant"):
        tape.call("cos", 0.3)


def _expression(x, y, z, cos, sin):
    """Every rewrite of the tape at least once: multiplications by 0, 1 and -1, additions
    of 0, negations of negations, ``x + (-y)``, a commuted product reused, constants
    folded, a division, ``cos`` and ``sin`` (plain floats: the reference value)."""
    xy = x * y
    return ((1.0 * x + 0.0) * (y - (-z)) + (x + (-y)) / 3.0 - (z * 2.0) * 3.0
            + cos(x) * sin(y) * xy - (y * x) * 0.5 + (-(-z)) * 0.0 + (-1.0 * z) * (x - 0.0)
            + dot([2.0, 0.0, -1.0], [x, y, cos(z)]) + (z - z) * y + xy / 1.0)


def test_tape_lines_compute_the_expression(rng):
    """The folded, reused and pruned lines, run as the generated kernels run them, give
    the expression evaluated directly in floats."""
    import math

    tape = Tape()
    q = [tape.input(f"q[{i}]") for i in range(3)]
    root = _expression(*q, lambda v: tape.call("cos", v), lambda v: tape.call("sin", v))
    tape.input("q[2] * q[2]")  # a line no output needs: pruned
    lines = tape.live([f"out = {root.name}"])
    assert len(lines) < tape.ops
    for _ in range(20):
        values = rng.uniform(-2.0, 2.0, 3)
        ns = {"q": values, "cos": math.cos, "sin": math.sin}
        exec("\n".join([*lines, f"out = {root.name}"]), ns)  # noqa: S102 - the tape's own lines
        want = _expression(*values.tolist(), math.cos, math.sin)
        assert abs(ns["out"] - want) <= 1e-14 * max(1.0, abs(want)), (values, ns["out"], want)


def test_snap_removes_rounding_residue_only():
    assert snap(np.cos(np.pi / 2)) == 0.0 and snap(-1.0 + 2e-16) == -1.0
    assert snap(0.5) == 0.5 and snap(1e-12) == 1e-12


# --- the generated kernels -----------------------------------------------------------------

def _random(seed, n, **options):
    return random_robot(np.random.default_rng(seed), n, **options)


def _with_drives(robot, rng):
    return robot.replace(joints=tuple(dataclasses.replace(j, armature=rng.uniform(0.05, 0.5))
                                      for j in robot.joints))


def _close(a, b, what, rel=1e-12):
    scale = max(1.0, float(np.max(np.abs(b))))
    assert np.max(np.abs(np.asarray(a) - b)) <= rel * scale, (what, a, b)


ROBOTS = {"planar2r": lambda: ARM, "puma560": lambda: PUMA,
          "stanford": lambda: kd.models.load("stanford"),
          "random1": lambda: _random(1, 1), "random4": lambda: _random(4, 4),
          "random7": lambda: _random(7, 7)}


@pytest.mark.slow  # the code-generation matrix
@pytest.mark.parametrize("name", list(ROBOTS))
def test_generated_kernels_equal_the_layers(name, rng):
    """Random chains have general axes through points off the link origin, prismatic
    joints, damping, friction, armature and a random gravity: every branch of the
    generator."""
    robot = _with_drives(ROBOTS[name](), rng)
    c = compiled(robot)
    n = robot.n
    for flags in (0, DK.ARMATURE | DK.FRICTION):
        gen = _codegen.dynamics_kernels(c.J, c.G, flags)
        for _ in range(5):
            q, qd, tau = rng.uniform(-2, 2, (3, n))
            a, b = np.empty(n), np.empty(n)
            assert gen.aba(c.J, c.G, q, qd, tau, flags, a) == 0
            DK.aba_ws(c.J, c.G, q, qd, tau, flags, b, c.work)
            _close(a, b, f"aba flags={flags}", 1e-11)
            if flags:
                continue
            assert gen.gravity(c.J, c.G, q, 0, a) == 0
            DK.gravity_ws(c.J, c.G, q, 0, b, c.work)
            _close(a, b, "gravity")
            assert gen.rnea(c.J, c.G, q, qd, tau, 0, a) == 0
            DK.rnea_ws(c.J, c.G, q, qd, tau, 0, b, c.work)
            _close(a, b, "rnea")
            for kflags in (0, DK.ARMATURE):
                e, f = np.empty(1), np.empty(1)
                gen.kinetic(c.J, c.G, q, qd, kflags, e)
                DK.kinetic_ws(c.J, c.G, q, qd, kflags, f, c.work)
                _close(e, f, "kinetic")
            gen.potential(c.J, c.G, q, 0, e)
            DK.potential_ws(c.J, c.G, q, 0, f, c.work)
            _close(e, f, "potential")


@pytest.mark.parametrize("which", ["panda", "random6"])
def test_generated_aba_against_pinocchio(which, rng):
    if which == "panda":
        path = erd_urdf(PANDA_URDF)
        robot = kd.Robot.from_urdf(path)
        model = reduced_to(pin.buildModelFromUrdf(path), robot)
        model.armature = np.zeros(model.nv)
    else:
        robot = _with_drives(_random(6, 6, prismatic=True), rng)
        model, _ = to_pinocchio(robot)  # with the rotors' armature
    flags = 0 if which == "panda" else DK.ARMATURE
    data = model.createData()
    c = compiled(robot)
    gen = _codegen.dynamics_kernels(c.J, c.G, flags)
    for _ in range(5):
        q, qd, tau = rng.uniform(-2, 2, (3, robot.n))
        qdd = np.empty(robot.n)
        assert gen.aba(c.J, c.G, q, qd, tau, flags, qdd) == 0
        _close(qdd, pin.aba(model, data, pin_q(model, q), qd, tau), "aba", 1e-11)
        g = np.empty(robot.n)
        gen.gravity(c.J, c.G, q, 0, g)
        _close(g, pin.computeGeneralizedGravity(model, data, pin_q(model, q)), "gravity")
        if flags == 0:  # (Pinocchio's RNEA would add the armature)
            gen.rnea(c.J, c.G, q, qd, tau, 0, g)
            _close(g, pin.rnea(model, data, pin_q(model, q), qd, tau), "rnea")


def test_generated_kernels_against_spec_planar2r(rng):
    """SPEC.md's closed forms of the planar arm (section 3), with parameters away from the
    defaults: an oracle that shares no code with the generator or the layer."""
    from test_dynamics import spec_planar

    p = dict(l1=0.7, l2=0.45, lc1=0.3, lc2=0.2, m1=2.5, m2=1.3, I1=0.11, I2=0.04, g0=9.81)
    arm = kd.models.planar2r(**p)
    c = compiled(arm)
    gen = _codegen.dynamics_kernels(c.J, c.G)
    out, e = np.empty(2), np.empty(1)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-2, 2, (3, 2))
        M, C, g, P = spec_planar(p, q, qd)
        tau = M @ qdd + C @ qd + g
        assert gen.gravity(c.J, c.G, q, 0, out) == 0
        _close(out, g, "gravity")
        assert gen.rnea(c.J, c.G, q, qd, qdd, 0, out) == 0
        _close(out, tau, "rnea")
        assert gen.aba(c.J, c.G, q, qd, tau, 0, out) == 0
        _close(out, qdd, "aba", 1e-10)
        gen.kinetic(c.J, c.G, q, qd, 0, e)
        _close(e, [0.5 * qd @ M @ qd], "kinetic")
        gen.potential(c.J, c.G, q, 0, e)
        _close(e, [P], "potential")


def test_generated_aba_reports_what_the_layers_does():
    # A massless last link: nothing moves with the last joint, whatever q.
    links = list(ARM.links)
    links[-1] = kd.Link(links[-1].name, 0.0, np.zeros(3), np.zeros((3, 3)))
    bare = ARM.replace(links=tuple(links))
    c = compiled(bare)
    gen = _codegen.dynamics_kernels(c.J, c.G)
    out = np.empty(2)
    args = (np.zeros(2), np.zeros(2), np.zeros(2), 0, out)
    assert gen.aba(c.J, c.G, *args) == DK.aba_ws(c.J, c.G, *args, c.work) == 2
    c = compiled(ARM)
    gen = _codegen.dynamics_kernels(c.J, c.G)
    bad = np.array([np.nan, 0.0])
    assert gen.aba(c.J, c.G, bad, np.zeros(2), np.zeros(2), 0, out) == NONFINITE
    assert gen.gravity(c.J, c.G, bad, 0, out) == NONFINITE
    assert gen.kinetic(c.J, c.G, np.zeros(2), bad, 0, out[:1]) == NONFINITE


# --- the specialised loop ------------------------------------------------------------------

def _gains(robot, w):
    m = np.diag(kd.mass_matrix(robot, np.zeros(robot.n)))
    return m * w**2, 2 * m * w


LAWS = {
    "none": lambda r, qs: None,
    "pd": lambda r, qs: PD(r, *_gains(r, 20.0), qs),
    "pd-gravity": lambda r, qs: PDGravity(r, *_gains(r, 10.0), qs, tau_max=50.0),
    "computed-torque": lambda r, qs: ComputedTorque(r, 25.0, 10.0,
                                                    tj.quintic(np.zeros(r.n), qs, 1.0)),
    "pd-plus": lambda r, qs: PDPlus(r, *_gains(r, 10.0), tj.minimum_jerk(np.zeros(r.n), qs, 1)),
    "slotine-li": lambda r, qs: SlotineLi(r, 5.0, 10.0, 1.0,
                                          tj.quintic(np.zeros(r.n), qs, 1.0),
                                          r.inertial_parameters() * 1.2),
}
FIELDS = ("q", "qd", "qdd", "tau", "energy", "V", "Vdot", "theta_hat")


def _agree(fast, slow, tol=1e-9):
    assert np.array_equal(fast.success, slow.success) and fast.message == slow.message
    for name in FIELDS:
        a, b = getattr(fast, name), getattr(slow, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_allclose(a, b, rtol=tol, atol=tol, err_msg=name)


@pytest.mark.slow  # the code-generation matrix
@pytest.mark.parametrize("law, limits", [(law, "ignore") for law in LAWS]
                         + [("pd-gravity", "clamp"), ("slotine-li", "stop")])
def test_one_law_loop_equals_the_loop_of_every_law(law, limits, monkeypatch):
    """The generic simulation runs the loop compiled for its law alone
    (``_codegen.law_kernel``): it gives what the package's loop of every law gives."""
    from kinedyn.control import _kernels as CK

    ctl = LAWS[law](ARM, np.array([0.5, -0.4]))
    t = np.linspace(0.0, 1.5, 31)
    kw = dict(method="rk4", substeps=10, tau=[0.3, -0.2], joint_limits=limits,
              codegen=False)  # the generic loop, whatever the disk cache holds
    one = simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ctl, **kw)
    code = 0 if ctl is None else ctl.code
    assert _codegen.law_kernel(code, limits == "clamp") is not CK.simulate_rows
    monkeypatch.setattr(_codegen, "law_kernel", lambda ctrl, clamp: CK.simulate_rows)
    every = simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ctl, **kw)
    _agree(one, every, tol=1e-12)


def test_one_law_loop_compiles_one_law_and_falls_back_without_a_cache(monkeypatch):
    """An instance of the loop for one law has the other laws and the hard stops pruned at
    compile time: handed another law's controller it applies no torque but the
    feed-forward, and handed the hard stops it does not stop the joints."""
    from kinedyn.control import _kernels as CK
    from kinedyn.control import _plugs
    from kinedyn.errors import KinedynError

    loop = _codegen.law_kernel(CK.PD_GRAVITY, False)
    mod = sys.modules[loop.py_func.__module__]
    assert mod is not CK and (mod.LAW, mod.CLAMP) == (CK.PD_GRAVITY, False)
    assert (CK.LAW, CK.CLAMP) == (_plugs.ANY_LAW, True)
    t = np.linspace(0.0, 0.5, 11)
    ct = LAWS["computed-torque"](ARM, np.array([0.5, -0.4]))
    kw = dict(method="rk4", substeps=5, tau=[0.3, -0.2], codegen=False)
    real = simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ct, **kw)
    free = simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, None, **kw)
    monkeypatch.setattr(_codegen, "law_kernel", lambda ctrl, clamp: loop)
    pruned = simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ct, **kw)
    np.testing.assert_array_equal(pruned.q, free.q)
    assert np.abs(real.q - free.q).max() > 1e-2 and np.isnan(pruned.V).all()
    arm = ARM.replace(joints=tuple(dataclasses.replace(j, lower=-0.3, upper=0.3)
                                   for j in ARM.joints))
    pd = LAWS["pd-gravity"](arm, np.array([0.5, -0.4]))
    unclamped = simulate(arm, [0.0, 0.0], [2.0, -1.0], t, pd, method="rk4", substeps=5,
                         joint_limits="clamp", codegen=False)
    assert np.abs(unclamped.q).max() > 0.31
    monkeypatch.undo()
    clamped = simulate(arm, [0.0, 0.0], [2.0, -1.0], t, pd, method="rk4", substeps=5,
                       joint_limits="clamp", codegen=False)
    assert np.abs(clamped.q).max() <= 0.3

    def no_cache(*args):
        raise KinedynError("kinedyn needs a writable directory")

    monkeypatch.setattr(_codegen, "_loops", {})
    monkeypatch.setattr(_codegen, "load", no_cache)
    assert _codegen.law_kernel(CK.PD_GRAVITY, False) is CK.simulate_rows
    # and codegen="auto" (the default) finds nothing compiled and runs the generic loop
    ctl = PDGravity(ARM, [50.0, 30.0], [10.0, 6.0], [0.3, 0.2])
    res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], np.linspace(0.0, 0.2, 21), ctl, method="rk4")
    assert res.success and not res.codegen


@pytest.mark.slow  # the code-generation matrix
@pytest.mark.parametrize("law", list(LAWS))
def test_codegen_loop_equals_the_generic_loop(law):
    ctl = LAWS[law](ARM, np.array([0.5, -0.4]))
    t = np.linspace(0.0, 1.5, 31)
    kw = dict(method="rk4", substeps=10, tau=[0.3, -0.2])
    _agree(simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ctl, codegen=True, **kw),
           simulate(ARM, [0.1, 0.2], [0.0, 0.3], t, ctl, **kw))


def test_codegen_puma_batch_euler_limits_and_a_wrong_model():
    qs = np.array([0.3, 0.6, -1.0, 0.2, 0.5, 0.1])
    Q0 = qs + np.random.default_rng(0).uniform(-0.3, 0.3, (3, 6))
    t = np.linspace(0.0, 0.5, 11)
    ctl = LAWS["pd-gravity"](PUMA, qs)
    for kw in (dict(method="rk4", substeps=20),
               dict(method="semi-implicit-euler", substeps=20, friction=True, armature=True)):
        _agree(simulate(PUMA, Q0, np.zeros((3, 6)), t, ctl, codegen=True, **kw),
               simulate(PUMA, Q0, np.zeros((3, 6)), t, ctl, **kw))
    # The controller's model is not the plant: its gravity is generated apart.
    heavy = PUMA.with_payload(2.0)
    wrong = PDGravity(heavy, *_gains(PUMA, 10.0), qs)
    _agree(simulate(PUMA, Q0[0], np.zeros(6), t, wrong, method="rk4", codegen=True),
           simulate(PUMA, Q0[0], np.zeros(6), t, wrong, method="rk4"))
    # Limits: a stop that ends the run, and hard stops.
    arm = ARM.replace(joints=tuple(dataclasses.replace(j, lower=-0.3, upper=0.3)
                                   for j in ARM.joints))
    tt = np.linspace(0.0, 2.0, 41)
    for mode in ("stop", "clamp"):
        fast = simulate(arm, [0.0, 0.0], [2.0, -1.0], tt, method="rk4", joint_limits=mode,
                        codegen=True)
        slow = simulate(arm, [0.0, 0.0], [2.0, -1.0], tt, method="rk4", joint_limits=mode)
        _agree(fast, slow)
        assert (fast.stop_time == slow.stop_time) or np.isnan(fast.stop_time)


def _counts_references(disp) -> bool:
    return disp.targetoptions.get("_nrt", True) is not False


def _defined_here(mod):
    """The compiled functions the module ``mod`` defines (not the layer's it imports)."""
    return {name: v for name, v in vars(mod).items()
            if hasattr(v, "targetoptions") and v.py_func.__module__ == mod.__name__}


def _calls(disp) -> set:
    """The global names a compiled function's code calls or reads."""
    return set(disp.py_func.__code__.co_names)


def test_every_instance_of_the_loop_counts_no_references_but_its_entry():
    """Nothing in the loop allocates (the kernels work in the simulation's workspace), so
    every function of every instance is compiled without reference counts (numba's
    ``_nrt=False``) but ``simulate_rows``, which makes the scratch; the generated plugs
    share the law's cos q, sin q with the plant's ABA. (The machine code of a step is read
    in :func:`test_light_codegen_loop_has_no_reference_counts_in_its_machine_code`.)"""
    from kinedyn.control import _kernels as CK
    from kinedyn.control import _plugs
    from kinedyn.control._kernels import COMPUTED_TORQUE, PD_GRAVITY, SLOTINE_LI
    from kinedyn.kernels._jit import InternalDispatcher, counts_references

    if not counts_references():
        pytest.skip("this numba has no _nrt option")
    c = compiled(ARM)
    heavy = compiled(ARM.with_payload(1.0))

    def module(Jc, Gc, ctrl, clamp):
        return _codegen.load(_codegen.source(c.J, c.G, 0, Jc, Gc, ctrl, clamp))

    mods = [CK, sys.modules[_codegen.law_kernel(SLOTINE_LI, True).py_func.__module__],
            module(c.J, c.G, PD_GRAVITY, False), module(c.J, c.G, SLOTINE_LI, True),
            module(heavy.J, heavy.G, COMPUTED_TORQUE, True)]
    for mod in mods:
        fns = _defined_here(mod)
        assert {"control", "_advance", "_run", "_clamp", "simulate_rows"} <= set(fns)
        assert _counts_references(mod.simulate_rows)  # the threads' entry: it allocates
        for name, fn in fns.items():
            inlined = fn.targetoptions.get("inline") == "always"  # typed in its callers
            if name not in ("simulate_rows", "min_eigenvalue") and not inlined:
                assert not _counts_references(fn), (mod.__name__, name)
        for name in ("control", "_advance", "_run", "_record", "_lyapunov",
                     "_clamp", "plant_aba", "model_gravity", "model_rnea", "plant_kinetic"):
            assert isinstance(getattr(mod, name), InternalDispatcher), (mod.__name__, name)
    _, _, pdg, _, ct = mods
    assert "aba_reusing" in _calls(pdg.plant_aba)
    assert "gravity_sharing" in _calls(pdg.model_gravity)
    # the energies are the plant's: generated, and the controller's V of the same
    assert pdg.model_kinetic is pdg.plant_kinetic and "kinetic" in _calls(pdg.plant_kinetic)
    # a controller's model that is not the plant (a payload): its V is the layer's on its
    # model; its RNEA is generated for it and still shares cos q, sin q (same joints)
    assert ct.model_kinetic is _plugs.model_kinetic
    assert "rnea_sharing" in _calls(ct.model_rnea) and "aba_reusing" in _calls(ct.plant_aba)
    # the laws without generated dynamics call the layer's
    sl = mods[3]
    assert "rnea_ws" in _calls(sl.model_rnea) and "aba" in _calls(sl.plant_aba)


LIGHT_LLVM = r"""
import numpy as np
import kinedyn as kd
from kinedyn.compiled import compiled
from kinedyn.control import PDGravity, _codegen, simulate
from kinedyn.control._kernels import PD_GRAVITY
arm = kd.models.load("puma560")
simulate(arm, np.zeros(6), np.zeros(6), np.linspace(0, 0.01, 3),
         PDGravity(arm, 100.0, 20.0, np.full(6, 0.3)), method="rk4", codegen=True)
c = compiled(arm)
mod = _codegen.load(_codegen.source(c.J, c.G, 0, c.J, c.G, PD_GRAVITY, False))
(sig,) = mod._advance.signatures  # compiled in this process: the caches are empty
ir = mod._advance.inspect_llvm(sig)
print("aba_reusing" in ir, ir.count("NRT_incref"), ir.count("NRT_decref"))
"""


@pytest.mark.slow  # a cold process: compiles the loop
def test_light_codegen_loop_has_no_reference_counts_in_its_machine_code(tmp_path):
    """What the flags promise, read from the compiled step itself: no NRT_incref or
    NRT_decref anywhere in a PD + gravity step's LLVM (its callees included). In a process
    with empty caches, so that the step is compiled there rather than loaded."""
    import subprocess

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               KINEDYN_CACHE=str(tmp_path / "kinedyn"))
    out = subprocess.run([sys.executable, "-c", LIGHT_LLVM], capture_output=True, text=True,
                         timeout=900, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.split() == ["True", "0", "0"]


def test_asking_whether_a_loop_is_compiled_traces_and_writes_nothing(tmp_path, monkeypatch):
    """``codegen="auto"`` asks first: in an empty cache the answer is no, and nothing was
    generated or written; once a loop is made, the index it leaves answers yes in a
    process that has not traced it."""
    from kinedyn.control._kernels import PD_GRAVITY

    monkeypatch.setenv("KINEDYN_CACHE", str(tmp_path))
    monkeypatch.setattr(_codegen, "_loops", {})
    c = compiled(ARM)
    args = (c.J, c.G, 0, c.J, c.G, PD_GRAVITY, False)

    def no_tracing(*a, **k):
        raise AssertionError("traced")

    with monkeypatch.context() as m:
        m.setattr(_codegen, "source", no_tracing)
        assert not _codegen.simulate_kernel_is_compiled(*args)
    assert not list((tmp_path / "generated").glob("*"))
    loop = _codegen.simulate_kernel(*args)
    ctl = LAWS["pd-gravity"](ARM, np.array([0.5, -0.4]))
    assert simulate(ARM, [0.1, 0.2], [0.0, 0.0], np.linspace(0, 0.1, 11), ctl,
                    method="rk4", codegen=True).success
    assert loop.overloads
    (index,) = (tmp_path / "generated").glob("index_*.txt")
    assert index.read_text() == loop.py_func.__module__
    monkeypatch.setattr(_codegen, "_loops", {})  # as in a new process
    with monkeypatch.context() as m:
        m.setattr(_codegen, "source", no_tracing)
        assert _codegen.simulate_kernel_is_compiled(*args)
        # other numbers (another law) have no index: not compiled
        assert not _codegen.simulate_kernel_is_compiled(*args[:5], PD_GRAVITY, True)


def test_codegen_cache_writes_once(tmp_path, monkeypatch):
    monkeypatch.setenv("KINEDYN_CACHE", str(tmp_path))
    src = "X = 1\n"
    m = _codegen.load(src)
    path = m.__file__
    assert path.startswith(str(tmp_path / "generated")) and m.X == 1
    assert _codegen.load(src) is m
    stamp = os.stat(path).st_mtime_ns
    del sys.modules[m.__name__]  # a new process: the file is there
    assert _codegen.load(src).X == 1 and os.stat(path).st_mtime_ns == stamp
    sys.modules.pop(m.__name__, None)
    # a module that fails to import is not left half-imported
    import hashlib

    bad = "X = 1 / 0\n"
    with pytest.raises(ZeroDivisionError):
        _codegen.load(bad)
    assert f"kinedyn_generated_{hashlib.sha256(bad.encode()).hexdigest()[:20]}" not in sys.modules


def test_codegen_errors(tmp_path, monkeypatch):
    ctl = LAWS["pd-gravity"](ARM, np.array([0.5, -0.4]))
    t = np.linspace(0, 0.1, 3)
    with pytest.raises(kd.ArgumentError, match="stack"):
        simulate([ARM, ARM.with_payload(0.5)], np.zeros((2, 2)), np.zeros(2), t, ctl,
                 method="rk4", codegen=True)
    with pytest.raises(kd.ArgumentError, match="compiled loop"):
        simulate(ARM, np.zeros(2), np.zeros(2), t, ctl, codegen=True)  # adaptive
    with pytest.raises(kd.ArgumentError, match="compiled loop"):
        simulate(ARM, np.zeros(2), np.zeros(2), t, ctl, tau=lambda tt: np.zeros(2),
                 method="rk4", codegen=True)
    blocked = tmp_path / "file"
    blocked.write_text("not a directory")
    monkeypatch.setenv("KINEDYN_CACHE", str(blocked))
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocked))
    from kinedyn import _cache

    monkeypatch.setattr(_cache.tempfile, "gettempdir", lambda: str(blocked))
    with pytest.raises(kd.KinedynError, match="KINEDYN_CACHE"):
        _cache.cache_dir("generated")


def _body(x):
    return x[0] + 1.0


def test_refcount_option_falls_back_when_numba_lacks_it(monkeypatch):
    from kinedyn.kernels import _jit

    body = _body
    with_option = _jit.kernel(refcount=False)(body)
    assert with_option.targetoptions.get("_nrt") is False
    monkeypatch.setattr(_jit, "counts_references", lambda: False)
    without = _jit.kernel(refcount=False)(body)
    assert "_nrt" not in without.targetoptions
    assert with_option(np.ones(1)) == without(np.ones(1)) == 2.0


def test_cli_simulate_codegen(capsys):
    import json

    from kinedyn import cli

    runs = []
    for extra in ([], ["--codegen"]):
        assert cli.main(["simulate", "planar2r", "--to", "0.8", "-0.4", "--duration", "2",
                         "--json", *extra]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    generic, generated = runs
    assert generated["codegen"] and not generic["codegen"] and generated["success"]
    np.testing.assert_allclose(generated["q_final"], generic["q_final"], atol=1e-12)
    assert generated["V_max_increase"] <= 1e-9
    assert cli.main(["simulate", "planar2r", "--to", "0.8", "-0.4", "--duration", "0.2",
                     "--codegen"]) == 0
    assert "code generated for this robot" in capsys.readouterr().out
