"""Closed-loop evaluation: suite metrics, the benchmark runner (``closed_loop.py``),
per-decision traces, the eight insight probes, the attention check and the IL-vs-RL report."""
