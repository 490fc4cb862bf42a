"""Visualisation of frpqp trajectories and libraries."""

MAX_FRAMES = 10_000
"""Most frames an animation takes (a GIF of more is no use, and its frames fill the memory)."""
