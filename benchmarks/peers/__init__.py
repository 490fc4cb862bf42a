"""Benchmark peers: the same problems solved by other tools, for side-by-side timing."""
