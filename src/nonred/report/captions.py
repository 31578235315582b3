"""Captions of the Snakemake report: what the paper shows, and what this run shows.

Every figure of the report gets a reStructuredText caption in two parts:
a description of what Orosz et al. (2019) show in the corresponding figure
(in our words), and the numbers this run measured for it, read from the
results tables, followed by the verdict of the claims that figure supports
(``claims.csv``). :func:`figure_captions` returns them all; the rule
``captions`` writes one ``.rst`` file per figure.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import pandas as pd

from nonred.analyse.metrics import paper_field_rows
from nonred.figures import FIGURES, named
from nonred.instrument.polybeam import poly_fwhm_deg
from nonred.names import POLY_ERROR_TYPES, weighting_kind, weighting_order

__all__ = ["ReportTables", "PAPER_TEXT", "figure_captions", "table_caption", "captions_from_files", "study_captions"]
__all__ += ["diffuse_captions"]

#: What the paper shows in each figure, by figure id (our words; figure numbers as in the paper).
PAPER_TEXT: dict[str, str] = {
    "fig01": "Fig. 1 of the paper: the 320-dish HERA core, a hexagon split into three sectors that are "
    "shifted against each other so that more baselines are distinct while the array stays redundantly "
    "calibratable.",
    "fig02": "Fig. 2: the scatter of the nominally redundant 14.6 m visibilities about the "
    "error-free one, per error type (columns) and level; the paper chose the levels so that low, fiducial and high "
    "give about 1 %, 10 % and 100 %.",
    "fig03": "Fig. 3: the relative gain error of the north-west antenna for cores with half, one "
    "and two times HERA's spacing, fiducial errors, no cutoff; the larger the array, the finer the spectral "
    "structure.",
    "fig04": "Fig. 4: power spectra of perfectly calibrated, error-free data with a Gaussian and an Airy "
    "beam of the same FWHM; the Gaussian beam removes the far-off sources and with them the wedge.",
    "fig05": "Fig. 5: the 21cmFAST power spectrum at z = 8.5 on the cylindrical grid, the yardstick of the "
    "cyan (1x) and orange (0.1x) contours of the later figures.",
    "fig06": "Fig. 6: no errors, fiducial errors with every baseline calibrated, and their difference; "
    "power moves from the wedge into the window and the low-k corner is lost.",
    "fig07": "Fig. 7: one error type at a time (columns) at low, fiducial and high levels (rows); low "
    "errors change little, high errors contaminate most of the window.",
    "fig08": "Fig. 8: fiducial errors, no cutoff, for the half-, normal- and double-spaced cores; "
    "longer baselines carry more leakage into the window.",
    "fig09": "Fig. 9: every unique baseline of the HERA core, with the 3x to 15x cutoffs drawn as circles.",
    "fig10": "Fig. 10: the north-west antenna's gain error for each cutoff; tighter cutoffs give smoother errors.",
    "fig11": "Fig. 11: fiducial errors calibrated with the 3x to 15x cutoffs and without; 3x and 6x "
    "recover most of the window, looser cutoffs progressively less.",
    "fig12": "Fig. 12: no errors, fiducial errors without a cutoff and with the 6x cutoff, and "
    "the differences; the cutoff keeps the window clean by confining the calibration error to the wedge, not by "
    "removing it.",
    # beyond the paper (issue 18): Figs. 2 and 7 for HERA's fitted beam and its per-antenna perturbations
    "fig02p": "Beyond the paper: Fig. 2 for HERA's fitted voltage beam (Fagnoni et al. 2019, "
    "hera_sim's PolyBeam), each antenna perturbed as in Choudhuri, Bull & Garsden (2021): main-lobe width, stretch, "
    "rotation of the stretched axes and sidelobe ripple, one type per panel at low, fiducial and high levels "
    "(config poly_errors). A rotation turns only a stretched beam, so rotation alone leaves the array redundant "
    "and its panel empty: a null test.",
    "fig07p": "Beyond the paper: Fig. 7 for the poly beam's perturbations, one type per column and "
    "level per row, every baseline calibrated (no cutoff); the rotation column equals the no-error spectrum.",
}

_FIG_NUMBER = re.compile(r"fig(\d\d)_")
#: Figures that show no sky (the layout, the redundancy and the 21 cm signal): their captions name none.
_NO_SKY = ("fig01", "fig05", "fig09")


@dataclass(frozen=True)
class ReportTables:
    """The results tables the captions quote."""

    window: pd.DataFrame
    cutoffs: pd.DataFrame
    scatter: pd.DataFrame
    gains: pd.DataFrame
    claims: pd.DataFrame
    seed: int
    sky: str = ""

    def clean(
        self,
        column: str = "f_clean_1",
        *,
        array: str = "hera",
        beam: str = "airy",
        errors: str = "fiducial",
        cut: str = "nocut",
    ) -> str:
        """A window metric of the figure seed as a percentage string, or ``n/a``."""
        w = self.paper_window()
        sel = w[
            (w["array"] == array)
            & (w["beam"] == beam)
            & (w["errors"] == errors)
            & (w["cut"] == cut)
            & (w["seed"] == self.seed)
        ]
        return f"{100 * float(sel[column].iloc[0]):.0f} %" if len(sel) else "n/a"

    def paper_window(self) -> pd.DataFrame:
        """The rows of the paper's axes: no noise, smooth gains, the paper's field."""
        w = paper_field_rows(self.window)
        for column, value in (("noise", "none"), ("gains", "smooth")):
            if column in w:
                w = w[w[column] == value]
        return w

    def gain(self, column: str, *, array: str = "hera", cut: str = "nocut") -> str:
        """A gain metric of the figure seed, or ``n/a``."""
        g = self.gains
        sel = g[(g["array"] == array) & (g["cut"] == cut) & (g["seed"] == self.seed)]
        return f"{float(sel[column].iloc[0]):.3g}" if len(sel) else "n/a"


def _pair(t: ReportTables, **kw: str) -> str:
    return f"{t.clean(**kw)} of the window, {t.clean('f_clean_lowk_1', **kw)} of the low-k corner"


def _cuts(t: ReportTables) -> list[str]:
    """The binary cutoffs of the HERA core's fiducial run (as drawn in Figs. 10, 11), then ``nocut``."""
    w = t.paper_window()
    w = w[(w["array"] == "hera") & (w["errors"] == "fiducial")]
    binary = {c for c in w["cut"] if weighting_kind(c) == "binary"}
    return sorted(binary, key=weighting_order) + ["nocut"]


def _run_fig01(t: ReportTables) -> str:
    row = t.cutoffs[t.cutoffs["cutoff"].astype(str) == "none"]
    if row.empty:
        return "This run: the cutoff table has no 'none' row."
    return f"This run: {int(row['n_bl'].iloc[0]):,} baselines in {int(row['n_group'].iloc[0]):,} redundant groups."


def _run_fig02(t: ReportTables) -> str:
    parts = [f"{r['type']} {r['level']} {100 * r['scatter']:.2f} %" for r in t.scatter.to_dict("records")]
    return "This run (median over frequency): " + "; ".join(parts) + "."


def _run_fig03(t: ReportTables) -> str:
    parts = [f"{a} {t.gain('frac_high_delay', array=a)}" for a in ("half", "hera", "double")]
    return (
        "This run, median fraction of gain-error power above 200 ns: "
        + ", ".join(parts)
        + f"; rms gain error of the HERA core {t.gain('rms_gain_error')}."
    )


def _run_fig04(t: ReportTables) -> str:
    poly = ""
    if t.clean(beam="poly", errors="none") != "n/a":
        poly = (
            f"; HERA poly beam (FWHM {poly_fwhm_deg(150e6):.1f} deg at 150 MHz, against the Airy beam's 9.8 deg) "
            f"{_pair(t, beam='poly', errors='none')}"
        )
    return (
        f"This run, clean (foregrounds below the signal): Gaussian {_pair(t, beam='gaussian', errors='none')}; "
        f"Airy {_pair(t, errors='none')}{poly}."
    )


def _run_fig05(t: ReportTables) -> str:
    return "The signal table is resources/eor21cmfast_z8.5.csv (21cmFAST 4.1.1, the paper's parameters)."


def _run_fig06(t: ReportTables) -> str:
    return f"This run, clean: no errors {_pair(t, errors='none')}; fiducial errors {_pair(t)}."


def _run_fig07(t: ReportTables) -> str:
    parts = [
        f"{e} {t.clean(errors=e)}"
        for e in (f"{k}-{lvl}" for k in ("position", "beamsize", "pointing") for lvl in ("low", "fiducial", "high"))
    ]
    return "This run, clean fraction of the window: " + ", ".join(parts) + "."


def _run_fig08(t: ReportTables) -> str:
    return "This run, clean: " + "; ".join(f"{a} {_pair(t, array=a)}" for a in ("half", "hera", "double")) + "."


def _run_fig09(t: ReportTables) -> str:
    parts = [f"{r['cutoff']}: {int(r['n_group'])} groups" for r in t.cutoffs.to_dict("records")]
    return "This run: " + ", ".join(parts) + "."


def _run_fig10(t: ReportTables) -> str:
    parts = [f"{c} {t.gain('frac_high_delay', cut=c)}" for c in _cuts(t)]
    return "This run, median fraction of gain-error power above 200 ns: " + ", ".join(parts) + "."


def _run_fig11(t: ReportTables) -> str:
    return "This run, clean: " + "; ".join(f"{c} {_pair(t, cut=c)}" for c in _cuts(t)) + "."


def _run_fig12(t: ReportTables) -> str:
    return (
        f"This run, clean: no errors {_pair(t, errors='none')}; fiducial, no cutoff {_pair(t)}; "
        f"fiducial, 6x {_pair(t, cut='cut6')}."
    )


def _run_poly_grid(t: ReportTables) -> str:

    parts = [
        f"{e} {t.clean(beam='poly', errors=e)}"
        for e in (f"{k}-{lvl}" for k in POLY_ERROR_TYPES for lvl in ("low", "fiducial", "high"))
    ]
    if all(p.endswith("n/a") for p in parts):
        return (
            "These scenarios are drawn by target poly and are not rows of window.csv; add a sweep with beams [poly] "
            "and these errors for their clean fractions."
        )
    return "This run, clean fraction of the window: " + ", ".join(parts) + "."


_RUN: dict[str, Callable[[ReportTables], str]] = {
    "fig01": _run_fig01,
    "fig02": _run_fig02,
    "fig03": _run_fig03,
    "fig04": _run_fig04,
    "fig05": _run_fig05,
    "fig06": _run_fig06,
    "fig07": _run_fig07,
    "fig08": _run_fig08,
    "fig09": _run_fig09,
    "fig10": _run_fig10,
    "fig11": _run_fig11,
    "fig12": _run_fig12,
    "fig02p": _run_poly_grid,
    "fig07p": _run_poly_grid,
}


def _claims_for(name: str, claims: pd.DataFrame) -> str:
    match = _FIG_NUMBER.match(name)
    if match is None:  # figures beyond the paper (fig02p_...) test none of its claims
        return ""
    number = int(match.group(1))
    rows = [r for r in claims.to_dict("records") if re.search(rf"Fig\. {number}\b", str(r["source"]))]
    if not rows:
        return ""
    verdicts = [f"``{r['claim']}`` {'holds' if r['holds'] in (True, 'true') else 'does NOT hold'}" for r in rows]
    return "Claims tested on this figure's data: " + "; ".join(verdicts) + " (see claims.csv)."


def figure_captions(tables: ReportTables) -> dict[str, str]:
    """One reStructuredText caption per figure of rule ``captions``: the paper's and the poly beam's.

    Parameters
    ----------
    tables : ReportTables
        The run's tables.

    Returns
    -------
    dict
        Figure name (as in ``results/figures``) -> caption text.
    """
    out = {}
    for fig in FIGURES:
        if fig.captions != "captions":
            continue
        parts = [PAPER_TEXT[fig.key], _RUN[fig.key](tables), _claims_for(fig.name, tables.claims)]
        if tables.sky and fig.key not in _NO_SKY:
            parts.append(f"Sky: {tables.sky}.")
        out[fig.name] = "\n\n".join(p for p in parts if p) + "\n"
    return out


def table_caption(claims: pd.DataFrame) -> str:
    """Caption of the claims table: how many claims hold."""
    n_ok = int((claims["holds"].astype(str) == "true").sum())
    return (
        f"The paper's statements tested on this run: {n_ok} of {len(claims)} hold. Each row names the "
        "section or figure of Orosz et al. (2019), the quantity read from the results, its value and the "
        "criterion (thresholds from the ``claims`` section of the config).\n"
    )


def captions_from_files(paths: Mapping[str, str], *, seed: int, sky: str = "") -> ReportTables:
    """Read the tables the captions need from their paths (keys as the fields of :class:`ReportTables`)."""
    return ReportTables(
        window=pd.read_csv(paths["window"]),
        cutoffs=pd.read_csv(paths["cutoffs"], keep_default_na=False),
        scatter=pd.read_csv(paths["scatter"]),
        gains=pd.read_csv(paths["gains"]),
        claims=pd.read_csv(paths["claims"], keep_default_na=False, dtype={"holds": str}),
        seed=int(seed),
        sky=sky,
    )


def _f3(value: object) -> str:
    """A number to three decimals; ``n/a`` for an empty cell (a single seed has no standard deviation)."""
    try:
        return f"{float(value):.3f}"
    except (TypeError, ValueError):
        return "n/a"


def _best_lines(optimum: pd.DataFrame, slice_name: str, metric: str, label: Callable[[dict], str]) -> str:
    rows = optimum[(optimum["slice"] == slice_name) & (optimum["metric"] == metric)].to_dict("records")
    if not rows:
        return f"(slice '{slice_name}' not run)"
    return "; ".join(
        f"{label(r)}: {r['best_weighting']} ({_f3(r['best_mean'])} ± {_f3(r['best_std'])}; within 1 sd: "
        f"{str(r['within_1sd']).replace(';', ', ')})"
        for r in rows
    )


def _answer_lines(answer: pd.DataFrame | None, metric: str) -> str:
    """The answer per scenario for one metric: best weighting, clean fraction, gain over no cutoff."""
    if answer is None or answer.empty or "metric" not in answer.columns:
        return "(slice 'hera' not run)"
    rows = answer[answer["metric"] == metric].to_dict("records")
    if not rows:
        return "(slice 'hera' not run)"

    def pct(value: object, std: object = None) -> str:
        text = f"{100 * float(value):.1f}" if _f3(value) != "n/a" else "n/a"
        return text + (f" ± {100 * float(std):.1f}" if std is not None and _f3(std) != "n/a" else "")

    return "; ".join(
        f"{r['scenario']}: {r['best_weighting']} ({pct(r['best_mean'], r['best_std'])} %, "
        f"{pct(r['gain_mean'], r['gain_std'])} points over no cutoff)"
        for r in rows
    )


def study_captions(optimum: pd.DataFrame, *, answer: pd.DataFrame | None = None) -> dict[str, str]:
    """Captions of the study figures (13-19), with this run's optima from ``optimum.csv``.

    ``answer`` (``results/study/answer.csv``, :func:`nonred.study.answer.answer_table`) gives the numbers of Fig. 19;
    without it that caption says the slice was not run.
    """
    lowk, whole = "f_clean_lowk_1", "f_clean_1"
    n_seeds = int(answer["n_seeds"].max()) if answer is not None and not answer.empty else 0
    captions = {
        "fig19": (
            "Beyond the paper: the study's answer for HERA. One scenario with every realism axis on (HERA's fitted "
            "poly beam with its fiducial per-antenna perturbations and position errors, GLEAM plus the diffuse "
            "Galactic sky, a 300 ns cable reflection that redcal tracks, a season of thermal noise, the gains "
            "smoothed as in HERA's H6C analysis and the foregrounds delay-filtered; bold black) and the same with "
            "exactly one axis returned to the paper's choice (coloured). Clean fraction against the weighting, "
            f"ordered by effective length; error bars are the standard deviation over {n_seeds} seeds.\n\n"
            "This run, best weighting by the seed mean for the low-k corner (clean %, mean ± sd; gain over no "
            "cutoff in percentage points, ± the sd of the per-seed difference): "
            + _answer_lines(answer, lowk)
            + ". Whole window: "
            + _answer_lines(answer, whole)
            + ".\n"
        ),
        "fig13": (
            "Beyond the paper (its Sec. 3.2 leaves the choice of cutoff open). Clean fractions of the EoR window "
            "against the weighting's effective baseline length (binary cutoff X, or Gaussian width X, in antenna "
            "separations), one curve per error level; bands are the scatter over seeds.\n\n"
            "This run, best weighting for the low-k corner (mean ± sd over seeds): "
            + _best_lines(optimum, "levels", lowk, lambda r: str(r["errors"]))
            + ".\n"
        ),
        "fig14": (
            "The best weighting's effective length against the error level (fiducial set scaled by F), for the whole "
            "window and the low-k corner; with thermal noise the short weightings pay for their noisier gains "
            "(the gains come from the noisy data, the spectrum from the noise-free data calibrated with them).\n\n"
            "This run, low-k corner, with and without noise: "
            + _best_lines(optimum, "noise", lowk, lambda r: f"noise {r['noise']}")
            + ". Whole window, by level: "
            + _best_lines(optimum, "levels", whole, lambda r: str(r["errors"]))
            + ".\n"
        ),
        "fig18": (
            "Beyond the paper (its Sec. 5: the sky model lacks diffuse Galactic emission): the weighting study on the "
            "GLEAM point sources alone (solid) and with a statistical Galactic synchrotron sky added (dashed; 237 K "
            "at 150 MHz, spectral index -2.5, angular spectrum of Santos, Cooray & Knox 2005), without antenna errors "
            "and with the fiducial ones. The diffuse sky is brightest on the shortest baselines, the ones a short "
            "cutoff calibrates on: does calibrating on them still win when they see the Galaxy? Top: no foreground "
            "filter; bottom (when the slice crosses filters): the calibrated data delay-filtered (DAYENU) before the "
            "power spectrum.\n\n"
            "This run, best weighting for the low-k corner: "
            + _best_lines(optimum, "diffuse", lowk, lambda r: f"{r['errors']} errors, diffuse {r['diffuse']}")
            + ". Whole window: "
            + _best_lines(optimum, "diffuse", whole, lambda r: f"{r['errors']} errors, diffuse {r['diffuse']}")
            + ".\n"
        ),
        "fig15": (
            "How the answer depends on the field (LST of the zenith) and on spectral structure in the gains.\n\n"
            "This run, low-k corner, by field: "
            + _best_lines(optimum, "fields", lowk, lambda r: str(r["field"]))
            + ". By gain structure: "
            + _best_lines(optimum, "gains", lowk, lambda r: f"{r['errors']} errors, {r['gains']} gains")
            + ".\n"
        ),
        "fig16": (
            "Beyond the paper (its Sec. 5 names low-pass filtering of the solutions as future work): every weighting's "
            "gain solution smoothed over frequency as HERA's pipeline does (hera_cal smooth_cal, DPSS least squares "
            "after removing one delay per antenna; dpss10 keeps delays below 100 ns, dpss30 below 33 ns), for the "
            "fiducial antenna errors, with and without a season of thermal noise, with smooth gains (solid) and with "
            "a 300 ns cable reflection of amplitude 1e-3 that redcal follows but smoothing removes from the solution "
            "(dashed); error bars are the scatter over seeds.\n\n"
            "This run, best weighting for the low-k corner: "
            + _best_lines(
                optimum,
                "practice",
                lowk,
                lambda r: f"{r['errors']} errors, noise {r['noise']}, {r['gains']} gains, smoothing {r['smoothing']}",
            )
            + ". With the delay filter (slice 'filter', low-k corner): "
            + _best_lines(optimum, "filter", lowk, lambda r: f"smoothing {r['smoothing']}, filter {r['filter']}")
            + ".\n"
        ),
        "fig17": (
            "Beyond the paper (its Sec. 5 asks for realistic beams): the Airy beam with fiducial errors against "
            "HERA's fitted poly beam (Fagnoni et al. 2019) with per-antenna perturbations as in Choudhuri, Bull & "
            "Garsden (2021): each perturbation alone at its fiducial level (antennas in place), all four with "
            "fiducial position errors (fiducial), and the same with one antenna stretched by 10 % (polyoutlier). "
            "Rotation alone "
            "turns a round beam and is a null test. Clean fractions against the weighting, mean ± sd over seeds.\n\n"
            "This run, best weighting for the low-k corner: "
            + _best_lines(optimum, "beams", lowk, lambda r: f"{r.get('beam', '?')} {r['errors']}")
            + ". Whole window: "
            + _best_lines(optimum, "beams", whole, lambda r: f"{r.get('beam', '?')} {r['errors']}")
            + ".\n"
        ),
    }
    return named(captions)


def diffuse_captions(window: pd.DataFrame, *, seed: int) -> dict[str, str]:
    """Captions of fig06d and fig11d: Figs. 6 and 11 on GLEAM plus the diffuse sky, against GLEAM alone.

    Parameters
    ----------
    window : pandas.DataFrame
        ``results/metrics/window_diffuse.csv``: the diffuse figures' scenarios
        and their point-source twins (column ``diffuse``).
    seed : int
        The figure seed.

    Returns
    -------
    dict
        ``fig06d_fiducial_diffuse`` and ``fig11d_cutoffs_diffuse`` -> caption text.
    """
    w = window[(window["seed"] == int(seed)) & (window["array"] == "hera") & (window["beam"] == "airy")]
    skies = [d for d in dict.fromkeys(w["diffuse"].astype(str)) if d != "none"]
    sky = skies[0] if skies else "none"

    def pct(errors: str, cut: str, diffuse: str, column: str) -> str:
        sel = w[(w["errors"] == errors) & (w["cut"] == cut) & (w["diffuse"].astype(str) == diffuse)]
        return f"{100 * float(sel[column].iloc[0]):.0f} %" if len(sel) else "n/a"

    def pair(errors: str, cut: str) -> str:
        return (
            f"{pct(errors, cut, sky, 'f_clean_1')} of the window, {pct(errors, cut, sky, 'f_clean_lowk_1')} of the "
            f"low-k corner (GLEAM alone: {pct(errors, cut, 'none', 'f_clean_1')}, "
            f"{pct(errors, cut, 'none', 'f_clean_lowk_1')})"
        )

    cuts = sorted({c for c in w["cut"].astype(str) if weighting_kind(c) == "binary"}, key=weighting_order)
    intro = (
        f"Beyond the paper: its Fig. {{n}} with the diffuse Galactic sky '{sky}' added to the GLEAM point sources "
        "(a statistical synchrotron map, each HEALPix pixel above the horizon simulated as a source at its centre). "
    )
    captions = {
        "fig06d": intro.format(n=6)
        + "No errors, fiducial errors with every baseline, and their difference.\n\n"
        + f"This run, clean: no errors {pair('none', 'nocut')}; fiducial errors {pair('fiducial', 'nocut')}.\n",
        "fig11d": intro.format(n=11)
        + "Fiducial errors calibrated with each cutoff and without.\n\n"
        + "This run, clean: "
        + "; ".join(f"{c} {pair('fiducial', c)}" for c in [*cuts, "nocut"])
        + ".\n",
    }
    return named(captions)
