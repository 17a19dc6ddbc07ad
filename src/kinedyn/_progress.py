"""The progress bars' class: tqdm's notebook bar (a widget) inside a Jupyter kernel that has
ipywidgets, its text bar everywhere else.

``tqdm.auto`` alone would choose the notebook bar in any Jupyter kernel and, without
ipywidgets, warn ("IProgress not found") on every bar before falling back to text; and it
decides once, when first imported. This decides per bar, silently.
"""
from __future__ import annotations

import importlib.util
import sys


def _in_kernel() -> bool:
    """Running in a Jupyter (ipykernel) kernel that draws widgets: not a terminal IPython,
    nor a Qt console or Spyder (tqdm.autonotebook's own test)."""
    if "ipykernel.zmqshell" not in sys.modules:
        return False
    try:
        shell = sys.modules["IPython"].get_ipython()
    except (KeyError, AttributeError):
        return False
    name = type(shell).__name__.lower()
    return shell is not None and "qt" not in name and "spyder" not in name


def _has_widgets() -> bool:
    try:
        return importlib.util.find_spec("ipywidgets") is not None
    except (ImportError, ValueError):
        return False


def tqdm_class():
    """``tqdm.notebook.tqdm`` where a notebook bar can be drawn, else ``tqdm.tqdm``; None
    without tqdm."""
    try:
        if _in_kernel() and _has_widgets():
            from tqdm.notebook import tqdm
        else:
            from tqdm import tqdm
    except ImportError:
        return None
    return tqdm
