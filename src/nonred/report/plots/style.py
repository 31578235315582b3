"""Common figure style and byte-reproducible saving."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

__all__ = ["new_figure", "save_figure", "RC"]

#: rcParams applied to every figure (no hashing of fonts or dates).
RC = {
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "pdf.fonttype": 42,
    "svg.hashsalt": "nonred",
    "path.simplify": False,
}


def new_figure(*, width: float = 6.5, height: float = 4.0, **subplot_kw) -> tuple[Figure, object]:
    """A figure and its axes with the project's style.

    Parameters
    ----------
    width, height : float
        Size in inches.
    **subplot_kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``nrows``,
        ``ncols``, ``sharex``, ...).

    Returns
    -------
    fig, axes
    """
    with plt.rc_context(RC):
        fig = Figure(figsize=(width, height), layout="constrained")
        axes = fig.subplots(**subplot_kw)
    return fig, axes


def _atomic_save(fig: Figure, path: Path, *, caption: str | None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fmt = path.suffix.lstrip(".")
    if fmt == "pdf":
        metadata = {"CreationDate": None, "ModDate": None, "Producer": "nonred", "Creator": "nonred"}
    elif fmt == "png":
        metadata = {"Software": "nonred"}
    else:
        metadata = {}
    if caption and fmt in ("pdf", "png"):
        metadata["Subject" if fmt == "pdf" else "Description"] = caption
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=f".{fmt}")
    os.close(fd)
    try:
        with plt.rc_context(RC):
            fig.savefig(tmp, format=fmt, metadata=metadata)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_figure(fig: Figure, *paths: str | os.PathLike, caption: str | None = None) -> None:
    """Save a figure to each path (format from the suffix), reproducibly.

    PDFs are written without creation or modification dates and PNGs
    without a software version, so the same figure gives the same bytes;
    each file is written to a temporary name and renamed, so a failure
    leaves no half-written figure.

    Parameters
    ----------
    fig : Figure
    *paths : path-like
        Output files, ``.pdf`` or ``.png`` (or any matplotlib format).
    caption : str, optional
        Stored in the file's metadata (PDF Subject, PNG Description).
    """
    for p in paths:
        _atomic_save(fig, Path(p), caption=caption)
