"""Speed benchmarks: the world against highway-env (``world_speed``), and PPO with PlanT
against SB3's ``MlpPolicy`` PPO (``ppo_speed``)."""
