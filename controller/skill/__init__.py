"""Skill models: NLPCA principal curve, DMP, DS-GMR, the steering-angle baseline, path metrics.

Everything here is pure numpy/scipy: arrays in (positions in metres, times in seconds), arrays out.
"""

from wary.controller.skill.base import Rollout, SkillModel
from wary.controller.skill.dmp import DMP
from wary.controller.skill.dsgmr import DSGMR
from wary.controller.skill.kinds import skill_from_dict
from wary.controller.skill.metrics import arc_length_resample, discrete_frechet, dtw_distance, rms_distance
from wary.controller.skill.nlpca import PrincipalCurve, principal_curve, time_aligned_mean
from wary.controller.skill.steering import SteeringParams, grid_tune, rollout_steering, steering_loss

__all__ = [
    "DMP",
    "DSGMR",
    "PrincipalCurve",
    "Rollout",
    "SkillModel",
    "SteeringParams",
    "arc_length_resample",
    "discrete_frechet",
    "dtw_distance",
    "grid_tune",
    "principal_curve",
    "rms_distance",
    "rollout_steering",
    "skill_from_dict",
    "steering_loss",
    "time_aligned_mean",
]
