"""Controllers with their Lyapunov functions, and the simulation that shows them at work.

>>> import numpy as np, kinedyn as kd
>>> from kinedyn import control
>>> arm = kd.models.planar2r()
>>> ctl = control.PDGravity(arm, Kp=[60.0, 40.0], Kd=[12.0, 8.0], q_des=[0.8, -0.4])
>>> res = control.simulate(arm, [0.0, 0.0], [0.0, 0.0], np.linspace(0.0, 4.0, 4001), ctl,
...                        method="rk4")
>>> bool(np.allclose(res.q[-1], [0.8, -0.4], atol=1e-3))
True
"""
from kinedyn.control.controllers import (PD, ComputedTorque, Controller, PDGravity, PDPlus,
                                         SlotineLi)
from kinedyn.control.simulate import (SimulationResult, StepSizeWarning, check_result_size,
                                      simulate)
from kinedyn.control.task_space import (CartesianCircle, CartesianPD, Impedance,
                                        OperationalSpace, PoseTarget, TaskReport,
                                        cartesian_circle)

__all__ = ["Controller", "PD", "PDGravity", "ComputedTorque", "PDPlus", "SlotineLi",
           "simulate", "SimulationResult", "StepSizeWarning", "check_result_size",
           "CartesianPD", "OperationalSpace", "Impedance", "cartesian_circle", "CartesianCircle",
           "PoseTarget", "TaskReport"]
