"""Sweeps and Monte Carlo: the TOML spec (spec), the executors (run), the result store (store) and
the summaries and envelope maps (summary)."""
