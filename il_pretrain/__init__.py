"""The privileged expert, expert data collection and (next) behaviour cloning."""
