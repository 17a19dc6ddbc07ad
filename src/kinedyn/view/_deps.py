"""The ``view`` extra's libraries, imported on first use with the install hint when missing."""
from __future__ import annotations

import importlib

HINT = "pip install 'kinedyn[view]'"


def _need(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"kinedyn.view needs {what}: {HINT}") from None


def viser():
    """The viser module (the web viewer)."""
    return _need("viser", "viser")


def trimesh():
    """The trimesh module (reads STL, OBJ, and DAE through pycollada)."""
    return _need("trimesh", "trimesh")
