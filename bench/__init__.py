"""Speed benchmarks: the world against highway-env (``world_speed``), PPO with PlanT against
SB3's ``MlpPolicy`` PPO (``ppo_speed``), and evaluation on local workers against Ray
(``backend_speed``)."""
