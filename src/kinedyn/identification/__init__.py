"""Identification of the dynamic parameters from data: base parameters, excitation
trajectories, least-squares, physically consistent and energy-based estimates."""
from kinedyn.identification.base import BaseParameters, base_parameters
from kinedyn.identification.estimate import IdentificationResult, identify, identify_energy
from kinedyn.identification.excitation import FourierExcitation, fourier_excitation
from kinedyn.identification.physical import pseudo_inertia

__all__ = ["BaseParameters", "base_parameters", "IdentificationResult", "identify",
           "identify_energy", "FourierExcitation", "fourier_excitation", "pseudo_inertia"]
from kinedyn.identification.data import (Estimate, Experiment, load_estimate,  # noqa: E402
                                         read_experiment, write_estimate)

__all__ += ["Experiment", "Estimate", "read_experiment", "write_estimate", "load_estimate"]
