"""examples/notebook.ipynb executed in a fresh Jupyter kernel (nbclient): each cell's last
expression shows itself as users see it: a figure as a PNG, an animation as a
self-contained HTML player, results as summaries (not whole arrays), the symbolic M and C in
the course's LaTeX symbols. Plus the progress bars' choice of tqdm's notebook bar."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("matplotlib")

import kinedyn as kd  # noqa: E402
from kinedyn import _progress  # noqa: E402

NOTEBOOK = Path(__file__).parent.parent / "examples" / "notebook.ipynb"
URL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//|https?://""", re.IGNORECASE)

# Appended to the notebook's copy: inside a real kernel, the progress bars pick tqdm's
# notebook bar when ipywidgets can draw it (faked present here: it is not a test
# dependency) and the text bar when it cannot.
PROBE = """\
from kinedyn import _progress
real = _progress.tqdm_class().__module__
_progress._has_widgets = lambda: True
print("in kernel:", _progress._in_kernel(), "| bar:", real, "| with widgets:",
      _progress.tqdm_class().__module__)"""


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(PROBE))
    run_dir = tmp_path_factory.mktemp("notebook")
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(run_dir)}})
    client.execute()  # raises CellExecutionError on any cell's error
    return nb


def _cell(nb, source_end: str):
    """The outputs of the code cell whose source ends with ``source_end``."""
    cells = [c for c in nb.cells if c.cell_type == "code"
             and c.source.rstrip().endswith(source_end)]
    assert len(cells) == 1, source_end
    return cells[0].outputs


def _data(outputs, mime: str) -> str:
    found = [o["data"][mime] for o in outputs
             if o.get("output_type") in ("execute_result", "display_data") and mime in o["data"]]
    assert found, f"no {mime} output among {[list(o.get('data', {})) for o in outputs]}"
    return found[0]


def test_figures_show_as_png(executed):
    import base64
    import io

    from PIL import Image

    for src in ("plot.arm(arm, [0.4, 0.9])", "plot.summary(arm, run)"):
        png = base64.b64decode(_data(_cell(executed, src), "image/png"))
        im = Image.open(io.BytesIO(png))
        assert im.size[0] > 200 and np.asarray(im.convert("L"), dtype=float).std() > 5.0


def test_animation_shows_as_self_contained_html(executed):
    page = _data(_cell(executed, "plot.animate(arm, run, max_frames=10, dpi=40)"), "text/html")
    assert page.count("data:image/png;base64") == 10 and "<script" in page
    assert not URL.search(page), URL.search(page)


def test_results_show_summaries(executed):
    run = _cell(executed, "run")
    text = _data(run, "text/plain")
    assert text.startswith("SimulationResult (success): rk4, 201 samples")
    assert "set point [0.8, -0.4]" in text and "array(" not in text
    assert "<table>" in _data(run, "text/html")
    ik = _data(_cell(executed, "both elbows"), "text/plain")
    assert ik.startswith("AnalyticIKResult: 2 solutions") and "array(" not in ik
    base = _data(_cell(executed, "base_parameters(arm)"), "text/plain")
    assert base.startswith("BaseParameters of planar2r: 6 of 20 parameters")
    assert "array(" not in base


def test_symbolic_matrices_in_the_symbols_of_latex(executed):
    from kinedyn.symbolic import derive

    dyn = derive(kd.models.planar2r(symbolic=True))
    M = _data(_cell(executed, "dyn.M"), "text/latex")
    C = _data(_cell(executed, "dyn.C"), "text/latex")
    assert "\\ell_{c1}" in M and "lc_{1}" not in M
    assert "\\dot{q}_{1}" in C and "qd_{1}" not in C
    # the very spelling of dyn.latex()
    for sym in ("\\ell_{c2}", "\\ell_{1}", "q_{2}"):
        assert sym in M and sym in dyn.latex()


def test_progress_bar_class_in_a_kernel(executed):
    out = "".join(o.get("text", "") for o in executed.cells[-1].outputs)
    assert "in kernel: True" in out
    assert "with widgets: tqdm.notebook" in out
    has_widgets = _progress._has_widgets()
    assert f"bar: {'tqdm.notebook' if has_widgets else 'tqdm.std'}" in out
    # no "IProgress not found" warning from any cell (tqdm.auto's without ipywidgets)
    for c in executed.cells:
        for o in c.get("outputs", []):
            assert "IProgress" not in o.get("text", "")


def test_progress_bar_class_outside_a_kernel():
    from tqdm import tqdm

    assert not _progress._in_kernel()
    assert _progress.tqdm_class() is tqdm


def test_simulate_and_certify_bars_use_it(monkeypatch):
    """The bars of simulate (and certify) come from kinedyn._progress."""
    import importlib

    sim = importlib.import_module("kinedyn.control.simulate")  # (the module, not the function)
    made = []

    class Bar:
        def __init__(self, **kw):
            made.append(kw)

        def update(self, k=1):
            self.n = getattr(self, "n", 0) + k

        def close(self):
            pass

    monkeypatch.setattr(_progress, "tqdm_class", lambda: Bar)
    arm = kd.models.planar2r()
    sim.simulate(arm, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 0.05, 6), method="RK45",
                 progress=True)
    assert made and made[0]["total"] > 0
    cert = importlib.import_module("kinedyn.properties.certify")

    assert isinstance(cert._bar(True, 3, "x"), Bar)
    assert cert._bar(False, 3, "x") is None


def test_notebook_is_committed_without_outputs():
    """The file in examples/ stays clean (outputs are the test's, not the repository's)."""
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code")
    assert sys.executable  # (the kernel is this interpreter's: ipykernel's native spec)


# -- the printouts themselves, outside a kernel -------------------------------------------------

def test_summaries_name_shapes_not_arrays():
    from kinedyn.control import PDGravity, simulate
    from kinedyn.identification import base_parameters, identify

    arm = kd.models.planar2r()
    ctl = PDGravity(arm, 60.0, 12.0, [0.8, -0.4])
    batch = simulate(arm, np.zeros((3, 2)), [0.0, 0.0], np.linspace(0, 0.5, 51), ctl,
                     method="rk4", substeps=5)
    text = repr(batch)
    assert text.startswith("SimulationResult (3 runs, 3 succeeded): rk4, 51 samples")
    assert "q, qd, qdd, tau (3, 51, 2)" in text and "array(" not in text
    assert len(text.splitlines()) < 8
    puma = kd.models.load("puma560")
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.normal(size=(3, 120, 6))
    tau = kd.rnea(puma, q, qd, qdd)
    res = identify(puma, q, qd, qdd, tau)
    text = repr(res)
    assert text.startswith(f"IdentificationResult (ols, success): {res.base.rank} base "
                           "parameters from 120 samples")
    assert f"({res.base.rank} in all)" in text and "array(" not in text
    assert "<table>" in res._repr_html_()
    base = repr(base_parameters(puma))
    assert base.startswith("BaseParameters of puma560: 36 of 60 parameters")
    assert "28 more: .table() lists all" in base and len(base.splitlines()) < 16
    ik = kd.ik_analytic(arm, np.array([[3.0, 0.0], [1.2, 0.7]]), full=True)
    text = repr(ik)
    assert text.startswith("AnalyticIKResult: 2 targets (2,), 0 to 2 solutions each")
    assert "1 of 2 targets" in text


def test_symbolic_matrices_print_with_the_course_symbols_in_sympy():
    import sympy as sp

    from kinedyn.symbolic import derive

    dyn = derive(kd.models.planar2r(symbolic=True))
    assert isinstance(dyn.M, sp.ImmutableMatrix) and dyn.M == sp.ImmutableMatrix(dyn.M)
    tex = sp.latex(dyn.M)
    assert "\\ell_{c1}" in tex and dyn.M._repr_latex_() == f"$\\displaystyle {tex}$"
    assert "\\dot{q}_{2}" in sp.latex(dyn.C) and "q_{1}" in sp.latex(dyn.g)
    # what is computed from them prints as sympy does (the symbols' names are plain)
    assert "lc_{1}" in sp.latex(dyn.M + sp.zeros(2, 2))
