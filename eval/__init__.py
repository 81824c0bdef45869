"""Metrics, drivers and the closed-loop benchmark; (next) the insight probes and the report."""
