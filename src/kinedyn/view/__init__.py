"""The robot in a 3-D viewer in the browser, and as one self-contained HTML file (the ``view``
extra: ``pip install 'kinedyn[view]'``, which brings viser and trimesh).

- :func:`scene`: what is drawn: the URDF's visual meshes (STL, DAE, OBJ; ``package://``
  resolved against the URDF's folder, ``$ROS_PACKAGE_PATH`` and example-robot-data), or joint
  and link primitives for a DH robot; link frames, centres of mass, the tool path, a motion;
- :func:`to_html` / :func:`save_html`: one HTML page that shows it (and plays the motion)
  with no network request; a :class:`Scene` shows itself in Jupyter (``_repr_html_``, an
  iframe with the page in it);
- :func:`show`, :func:`teach`, :func:`play`: the live viewer (a local web server): joint
  sliders, a motion's time slider.

The shapes hang on the frames of :func:`kinedyn.link_poses`, so the viewer shows fk. viser
and trimesh are imported on first use: ``import kinedyn.view`` needs neither, and a function
that needs them says which extra to install.

>>> import kinedyn as kd
>>> s = kd.view.scene("planar2r", q=[0.5, -0.3])
>>> s.meshes, s.success
('primitives', True)
"""
from kinedyn.view.api import play, save_html, show, teach, to_html
from kinedyn.view.export import iframe
from kinedyn.view.live import Viewer
from kinedyn.view.meshes import Geometry, Visual, resolve
from kinedyn.view.scene import Motion, Scene, scene

__all__ = ["scene", "Scene", "Motion", "Visual", "Geometry", "to_html", "save_html", "iframe",
           "show", "teach", "play", "Viewer", "resolve"]
