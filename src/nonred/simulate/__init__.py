"""Simulation: visibilities of a non-redundant array."""
