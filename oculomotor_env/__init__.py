"""oculomotor-env: the bilaminar active-pulley human eye plant in MuJoCo.

The plant (:class:`oculomotor_env.plant.Plant`) is the physics: globe, eight Hill-type strands
(LR_GL, LR_OL, MR_GL, MR_OL, SR, IR, SO, IO), LR and MR pulley tubes with eight suspensions
each. It knows nothing about reinforcement learning.
"""

from oculomotor_env.model import STRANDS, SUSPENSIONS, build_plant_model
from oculomotor_env.params import ParameterError, PlantParams, load_params
from oculomotor_env.plant import Plant, PlantDivergenceError

__version__ = "0.1.0"

__all__ = [
    "Plant",
    "PlantDivergenceError",
    "PlantParams",
    "ParameterError",
    "STRANDS",
    "SUSPENSIONS",
    "build_plant_model",
    "load_params",
]
