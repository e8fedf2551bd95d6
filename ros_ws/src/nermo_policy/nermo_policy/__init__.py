"""Foot-polar action decoder (gait clock + leg IK), Gymnasium environment, multifunctional reward, PPO training/evaluation and the policy node."""
