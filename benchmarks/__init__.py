"""Benchmarks (speed is measured here, never in timed tests). ``python -m benchmarks``."""
