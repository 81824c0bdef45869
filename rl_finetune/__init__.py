"""PPO fine-tuning of a BC PlanT: reward terms, the env over a suite split, one PPO run,
several runs and their weight soup, and the ``finetune`` entry point."""
