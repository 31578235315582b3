"""Tables 1 and 2 of Orosz et al. (2019), as CSV and LaTeX.

Table 2 (``cutoffs``) counts, for each baseline-length cutoff, the
baselines and unique baselines that enter calibration and the median
thermal-noise gain error; Table 1 (``errors``) lists the non-redundancy
levels of the configuration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from nonred.instrument.layout import Layout, cutoff_group_mask, minimum_cutoff, thermal_gain_error
from nonred.names import weighting_label

__all__ = ["cutoff_table", "cutoff_table_latex", "errors_table_latex", "percent"]


def percent(fraction: float) -> str:
    """A percentage as the paper prints it: one decimal below 10 %, none from 10 % on."""
    p = 100.0 * fraction
    return f"{p:.1f}\\%" if p < 10 else f"{p:.0f}\\%"


def cutoff_table(layout: Layout, cutoffs: Sequence[float]) -> pd.DataFrame:
    """Table 2: baselines, unique baselines and thermal gain error per cutoff.

    Parameters
    ----------
    layout : Layout
    cutoffs : sequence of float
        Cutoffs in multiples of ``layout.sep``; the rows ``minimum`` (found
        by the rank test, :func:`nonred.instrument.layout.minimum_cutoff`) and
        ``none`` (every baseline) are always added, first and last.

    Returns
    -------
    pandas.DataFrame
        Columns ``cutoff`` (``minimum``, the numbers as given, ``none``),
        ``cutoff_sep`` (the cutoff in units of ``sep``; NaN for none),
        ``n_bl``, ``pct_bl``, ``n_group``, ``pct_group`` and
        ``median_gain_error`` (units of visibility N/S).
    """
    rows = []
    minimum = minimum_cutoff(layout)
    entries: list[tuple[str, float | None]] = [("minimum", minimum)]
    for c in cutoffs:
        if float(c) < minimum - 1e-9:
            raise ValueError(
                f"Table 2 cutoff {c} is below the minimum calibratable cutoff "
                f"{minimum:.4f} x sep ({minimum * layout.sep:.3f} m)"
            )
        entries.append((weighting_label(float(c), style="scale"), float(c)))
    entries.append(("none", None))
    for label, c in entries:
        mask = cutoff_group_mask(layout, c)
        n_bl = int(layout.group_count[mask].sum())
        rows.append(
            {
                "cutoff": label,
                "cutoff_sep": np.nan if c is None else float(c),
                "n_bl": n_bl,
                "pct_bl": 100.0 * n_bl / layout.n_bl,
                "n_group": int(mask.sum()),
                "pct_group": 100.0 * mask.sum() / layout.n_group,
                "median_gain_error": thermal_gain_error(layout, mask),
            }
        )
    return pd.DataFrame(rows)


def cutoff_table_latex(table: pd.DataFrame) -> str:
    """Table 2 as a LaTeX ``tabular`` (to be ``\\input`` by the manuscript)."""
    lines = [
        r"\begin{tabular}{cccc}",
        r"\hline",
        r"Cutoff ($\times$ shortest separation) & Baselines (\%) & Unique baselines (\%) & "
        r"Median thermal gain error (N/S) \\",
        r"\hline",
    ]
    for row in table.itertuples(index=False):
        label = {"minimum": "Minimum", "none": "No cutoff"}.get(row.cutoff, f"{row.cutoff}$\\times$")
        lines.append(
            f"{label} & {row.n_bl:,} ({percent(row.pct_bl / 100)}) & "
            f"{row.n_group:,} ({percent(row.pct_group / 100)}) & {row.median_gain_error:.3f} \\\\".replace(",", "{,}")
        )
    lines += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(lines)


def errors_table_latex(levels: Mapping[str, Mapping[str, float]]) -> str:
    """Table 1: the error levels (position in m, beam size and pointing in degrees)."""
    lines = [
        r"\begin{tabular}{lccc}",
        r"\hline",
        r" & Position (m) & Beam size ($^\circ$ of FWHM) & Pointing ($^\circ$) \\",
        r"\hline",
    ]
    for level in ("low", "fiducial", "high"):
        vals = [levels[t][level] for t in ("position", "beamsize", "pointing")]
        lines.append(f"{level.capitalize()} & {vals[0]:g} & {vals[1]:g} & {vals[2]:g} \\\\")
    lines += [r"\hline", r"\end{tabular}", ""]
    return "\n".join(lines)
