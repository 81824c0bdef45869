"""PlanT 2.0 and its stable-baselines3 policy wrapper (not built yet)."""
