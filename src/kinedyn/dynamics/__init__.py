"""Numeric dynamics: inverse (RNEA) and forward (ABA) dynamics, ``M``, ``C``, ``g``, energies.

All compiled (numba), batched over leading dimensions. Rigid-body terms by default; the
``armature`` and ``friction`` flags add the joints' rotor inertia and friction where a model
carries them.
"""
from kinedyn.dynamics.coriolis import coriolis_matrix
from kinedyn.dynamics.crba import mass_matrix
from kinedyn.dynamics.energy import kinetic_energy, potential_energy
from kinedyn.dynamics.forward import forward_dynamics
from kinedyn.dynamics.gravity import gravity_vector
from kinedyn.dynamics.inverse import rnea

__all__ = ["rnea", "mass_matrix", "coriolis_matrix", "gravity_vector", "forward_dynamics",
           "kinetic_energy", "potential_energy"]
