"""Gymnasium environments on the plant: Oculomotor/Fixation-v0 and Oculomotor/Saccade-v0."""

from oculomotor_env.envs.base import OBSERVATION_STRUCTURE, REWARD_TERMS, OculomotorEnv
from oculomotor_env.envs.fixation import FixationEnv
from oculomotor_env.envs.saccade import SaccadeEnv

__all__ = ["OculomotorEnv", "FixationEnv", "SaccadeEnv", "OBSERVATION_STRUCTURE", "REWARD_TERMS"]
