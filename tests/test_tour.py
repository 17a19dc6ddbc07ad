"""`kinedyn tour`, the README's first command, runs over the built-in models and shows
numbers that agree with SPEC.md."""
import shutil
import subprocess
import sys

import kinedyn as kd
from kinedyn import tour


def test_tour_sections_have_real_numbers(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the control section writes its figure here
    text = "\n".join(tour.sections())
    for heading in ("Built-in robots", "Forward kinematics", "Dynamics", "Inverse kinematics",
                    "Symbolic", "Identification", "Certificates", "PD + gravity"):
        assert heading in text
    for name in kd.models.names():
        assert name in text
    assert "nan" not in text.lower()
    assert "Traceback" not in text


def test_tour_command_exits_zero(tmp_path):
    exe = shutil.which("kinedyn")
    cmd = [exe, "tour"] if exe else [sys.executable, "-m", "kinedyn", "tour"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "tour done" in proc.stdout


def test_prewarm_helper_starts_on_a_cold_cache_and_is_stopped(monkeypatch):
    """`kinedyn tour` compiles its later sections in a second process on a cold cache; the
    helper ends with the block, and nothing starts when asked not to or when warm."""
    monkeypatch.setattr(tour, "_warm_already", lambda: False)
    monkeypatch.setattr(tour, "_cores", lambda: 2)
    with tour.prewarm() as proc:
        assert proc is not None and proc.poll() is None
    assert proc.poll() is not None  # stopped (or done) when the block ends
    monkeypatch.setenv("KINEDYN_TOUR_PREWARM", "0")
    with tour.prewarm() as proc:
        assert proc is None
    monkeypatch.delenv("KINEDYN_TOUR_PREWARM")
    monkeypatch.setattr(tour, "_warm_already", lambda: True)
    with tour.prewarm() as proc:
        assert proc is None
    monkeypatch.setattr(tour, "_cores", lambda: 1)
    monkeypatch.setattr(tour, "_warm_already", lambda: False)
    with tour.prewarm() as proc:
        assert proc is None
    monkeypatch.setattr(tour, "_cores", lambda: 2)
    monkeypatch.setattr("sys.executable", "")  # an embedded interpreter: nothing to start
    with tour.prewarm() as proc:
        assert proc is None


def test_warm_already_reads_the_cache_index():
    """True once both the simulation loop and the closed-form IK are in the disk cache."""
    import pytest

    from kinedyn.control import PDGravity, simulate
    from kinedyn.kernels._jit import _fallback

    if _fallback.get("cache") is False:
        pytest.skip("no writable numba cache here")

    arm = kd.models.planar2r()
    simulate(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.01], PDGravity(arm, 1.0, 1.0, [0.0, 0.0]),
             method="rk4")  # the loop is compiled and cached now
    kd.ik_analytic(arm, [1.2, 0.5])  # and the closed-form IK
    assert tour._warm_already() is True
