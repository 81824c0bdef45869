"""plantrl: fine-tune imitation-learned object-level driving planners with RL."""

__version__ = "0.1.0"
