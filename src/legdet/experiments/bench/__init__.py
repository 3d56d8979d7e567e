"""Benchmarks behind ``legdet bench``: speed against plain references, quality on held-out data."""
