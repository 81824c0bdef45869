"""PlanT 2.0 (``plant.py``), its checkpoint format, PlanT as a stable-baselines3 policy,
and every driver that acts through a plan: the privileged expert, the lane follower and the
PlanT driver (``expert.py``, ``drivers.py``)."""
