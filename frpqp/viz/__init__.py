"""Visualisation of frpqp trajectories and libraries."""
