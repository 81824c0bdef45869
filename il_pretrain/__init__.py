"""Imitation: expert data collection (``collect.py``), behaviour cloning (``bc.py``) and
DAgger rounds (``dagger.py``)."""
