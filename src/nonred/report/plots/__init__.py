"""Figure functions, one per figure of the paper.

Each ``figNN_*`` function takes already-computed data (xarray datasets or
arrays), returns a :class:`matplotlib.figure.Figure`, and never reads the
config or writes a file; :func:`nonred.report.plots.style.save_figure` writes it.
"""
