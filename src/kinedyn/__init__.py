"""kinedyn: kinematics and dynamics of robot manipulators.

>>> import kinedyn as kd
>>> arm = kd.models.load("planar2r")
>>> arm.n
2

The later floors (identification, derivatives, properties, trajectories, control and
simulation, plots) load on first use: ``kd.certify``, ``kd.simulate``, ``kd.plot`` ... are
there, but ``import kinedyn`` does not import scipy's optimisers, cvxpy or matplotlib.
"""
import importlib as _importlib
import os as _os

# User code may run numba's OpenMP pool (kinedyn's own batches use threads of their own):
# its default spin-wait keeps idle workers busy, which stalls every parallel call by
# milliseconds when another process holds a core. A user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from kinedyn import models  # noqa: E402
from kinedyn import symbolic  # noqa: E402  (lazy: sympy and symengine load on first use)
from kinedyn.errors import (ArgumentError, JointLimitError, KinedynError, ModelError,  # noqa: E402
                            ShapeError, UnreachableError)
from kinedyn.kinematics import (fk, jacobian, jacobian_condition, jacobian_dot_qd,  # noqa: E402
                                link_poses, manipulability)
from kinedyn.kinematics import AnalyticIKResult, IKResult, ik, ik_analytic  # noqa: E402
from kinedyn.dynamics import (coriolis_matrix, forward_dynamics, gravity_vector,  # noqa: E402
                              kinetic_energy, mass_matrix, potential_energy, rnea)
from kinedyn.dynamics.regressor import (kinetic_energy_regressor,  # noqa: E402
                                        potential_energy_regressor, regressor)
from kinedyn.dynamics.derivatives import (ForwardDynamicsDerivatives,  # noqa: E402
                                          Linearization, RneaDerivatives,
                                          forward_dynamics_derivatives, gravity_jacobian,
                                          linearize, mass_matrix_derivatives, mass_matrix_dot,
                                          mass_matrix_inverse, rnea_derivatives)
from kinedyn.model import DHRow, Joint, Link, MimicJointWarning, Robot  # noqa: E402
from kinedyn.models import as_robot  # noqa: E402

__version__ = "0.2.0"

# name -> module, imported on first access (PEP 562).
_LAZY = {
    "identification": "kinedyn.identification", "properties": "kinedyn.properties",
    "trajectory": "kinedyn.trajectory", "control": "kinedyn.control", "plot": "kinedyn.plot",
    "view": "kinedyn.view",
    "base_parameters": "kinedyn.identification", "BaseParameters": "kinedyn.identification",
    "identify": "kinedyn.identification", "identify_energy": "kinedyn.identification",
    "IdentificationResult": "kinedyn.identification",
    "fourier_excitation": "kinedyn.identification",
    "FourierExcitation": "kinedyn.identification",
    "certify": "kinedyn.properties", "PropertyReport": "kinedyn.properties",
    "PropertyEntry": "kinedyn.properties",
    "simulate": "kinedyn.control", "SimulationResult": "kinedyn.control",
    "warmup": "kinedyn._warmup", "warmup_jobs": "kinedyn._warmup",
    "WarmupResult": "kinedyn._warmup",
}


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'kinedyn' has no attribute {name!r}")
    module = _importlib.import_module(target)
    value = module if target.rsplit(".", 1)[-1] == name else getattr(module, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "Robot", "Joint", "Link", "DHRow", "as_robot", "MimicJointWarning", "models", "symbolic",
    "KinedynError", "ShapeError", "ModelError", "UnreachableError", "JointLimitError",
    "ArgumentError",
    "fk", "link_poses", "jacobian", "jacobian_dot_qd", "manipulability", "jacobian_condition",
    "ik", "ik_analytic", "IKResult", "AnalyticIKResult",
    "rnea", "mass_matrix", "coriolis_matrix", "gravity_vector", "forward_dynamics",
    "kinetic_energy", "potential_energy",
    "regressor", "kinetic_energy_regressor", "potential_energy_regressor",
    "rnea_derivatives", "forward_dynamics_derivatives", "gravity_jacobian",
    "mass_matrix_derivatives", "mass_matrix_dot", "mass_matrix_inverse", "linearize",
    "RneaDerivatives", "ForwardDynamicsDerivatives", "Linearization",
    *_LAZY,
]
