"""Gymnasium wrappers that put the papers' safety controllers between a policy and a robot,
and the detectors ``DetectorShield`` can take (``body_detector``; ``LearnedDetector`` needs
torch, the ``rl`` extra, only when it is loaded)."""

from phri_envs.shields.body_detector import BodyCollisionDetector
from phri_envs.shields.detector_shield import DetectorShield
from phri_envs.shields.energy_shield import EnergyShield
from phri_envs.shields.learned_detector import LearnedDetector

__all__ = ["BodyCollisionDetector", "DetectorShield", "EnergyShield", "LearnedDetector"]
