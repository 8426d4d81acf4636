"""Adversarial human training recipes (stable-baselines3) and small trained checkpoints.

Needs the ``rl`` extra (stable-baselines3, torch). Run from the repository root:
``python -m policies.train_adversary --help``, ``python -m policies.evaluate_adversary --help``.
"""
