"""Figures and animations (matplotlib, the ``plot`` extra: ``pip install kinedyn[plot]``).

Every function builds its own :class:`matplotlib.figure.Figure` (no pyplot state, so it
works headless) and returns it, unless an ``ax`` is given to draw into. Save with
``fig.savefig("arm.png")``; in Jupyter a figure shows itself as the last expression of a
cell (``_repr_png_``), and so does an animation (an HTML player).

- :func:`arm`: the arm at a configuration, planar (2-D) or in 3-D with its link frames;
- :func:`workspace`: the points the tool reaches: in the plane for a planar arm, a 3-D
  point cloud for a spatial one;
- :func:`trajectories`: joint positions, velocities and torques of a simulation or a
  trajectory, with the run's reference and tracking error (or its set point);
- :func:`lyapunov`: ``V(t)``, its predicted derivative and the energy of a simulation;
- :func:`ik_branches`: every closed-form IK solution of a target;
- :func:`summary`: a controlled run on one page (q and its reference, the tracking error,
  tau, V and, for a planar arm, the arm);
- :func:`animate`: a simulation as a GIF (pillow) or a self-contained HTML page (nothing
  fetched from a network).

Axis labels carry units from the robot's joint kinds (``rad``, ``rad/s``, ``N m``; ``m``,
``m/s``, ``N`` for prismatic joints); the joints' legend sits beside the axes, so long URDF
joint names fit.
"""
from kinedyn.plot.figures import (animate, arm, ik_branches, lyapunov, summary, trajectories,
                                  workspace)

__all__ = ["arm", "workspace", "trajectories", "lyapunov", "ik_branches", "summary", "animate"]
