"""Calibration: redundant calibration, baseline weightings, smoothing of the solutions."""
