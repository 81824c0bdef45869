"""Reward terms and PPO fine-tuning (not built yet)."""
