"""The paper's claims, tested against this run's results.

Each test turns one statement of Orosz et al. (2019) into a number read
from the pipeline's tables (``cutoffs.csv``, ``window.csv``,
``redundancy.csv``, ``gains.csv``) and a criterion whose thresholds come
from the ``claims`` section of the config. A claim that fails is a result,
not an error: it is written with ``holds = False``. A claim whose inputs
were not run (for example a cutoff missing from an overlay) is written with
``holds = False`` and the value ``not run``, so that nothing is silently
dropped.

Window metrics are averaged over the seeds present before they are
compared.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from nonred.analyse.metrics import paper_field_rows
from nonred.names import weighting_label, weighting_length, weighting_order

__all__ = [
    "CLAIM_COLUMNS",
    "Claim",
    "table2_claim",
    "scatter_claims",
    "window_claims",
    "gain_claims",
    "evaluate_claims",
    "claims_table",
    "claims_markdown",
]

#: Columns of results/claims.csv, in order.
CLAIM_COLUMNS = ("claim", "source", "statement", "quantity", "value", "criterion", "holds")

NOT_RUN = "not run"


@dataclass(frozen=True)
class Claim:
    """One tested statement of the paper (a row of ``claims.csv``)."""

    claim: str
    source: str
    statement: str
    quantity: str
    value: str
    criterion: str
    holds: bool


class _Missing(LookupError):
    """A scenario a claim needs is not in the results."""


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1e-2 and x != 0 else f"{x:.3f}"


def _fmts(values: Sequence[float]) -> str:
    return ", ".join(_fmt(v) for v in values)


def _guard(
    make: Callable[[], Claim], *, claim: str, source: str, statement: str, quantity: str, criterion: str
) -> Claim:
    """Run ``make``; if a scenario is missing, return the claim as not run."""
    try:
        return make()
    except _Missing as err:
        return Claim(claim, source, statement, quantity, f"{NOT_RUN} ({err})", criterion, False)


# --------------------------------------------------------------------------
# Table 2
# --------------------------------------------------------------------------


def table2_claim(cutoffs: pd.DataFrame, expected: Sequence[Mapping[str, Any]], *, decimals: int = 3) -> Claim:
    """Table 2 of the paper reproduced exactly (counts, and the noise column to ``decimals``).

    Parameters
    ----------
    cutoffs : DataFrame
        ``results/tables/cutoffs.csv``.
    expected : sequence of mapping
        The paper's rows: ``cutoff`` (``minimum``, a multiple of the
        separation, or ``none``), ``n_bl``, ``n_group``, ``median_gain_error``.
    decimals : int
        Decimals to which the paper quotes ``median_gain_error``.
    """
    got = {str(r["cutoff"]): r for r in cutoffs.to_dict("records")}
    bad: list[str] = []
    for row in expected:
        key = _cutoff_key(row["cutoff"])
        have = got.get(key)
        if have is None:
            bad.append(f"{key}: missing")
            continue
        if int(have["n_bl"]) != int(row["n_bl"]) or int(have["n_group"]) != int(row["n_group"]):
            bad.append(f"{key}: {have['n_bl']}/{have['n_group']} vs {row['n_bl']}/{row['n_group']}")
        if round(float(have["median_gain_error"]), decimals) != round(float(row["median_gain_error"]), decimals):
            bad.append(f"{key}: noise {float(have['median_gain_error']):.{decimals}f} vs {row['median_gain_error']}")
    value = f"{len(expected) - len(bad)} of {len(expected)} rows equal" + (f" ({'; '.join(bad)})" if bad else "")
    return Claim(
        "table2_exact",
        "Table 2",
        "The HERA core has 51,040 baselines in 1,501 groups; each cutoff keeps the paper's numbers of baselines and "
        "groups, and the median thermal gain error matches the paper's column.",
        "n_bl, n_group and median_gain_error per cutoff (cutoffs.csv)",
        value,
        f"every row equal (gain error to {decimals} decimals)",
        not bad,
    )


def _cutoff_key(cutoff: Any) -> str:
    """The ``cutoff`` label of a row of cutoffs.csv (``minimum``, ``3``, ``2.5``, ``none``)."""
    if isinstance(cutoff, str):
        return cutoff
    return weighting_label(float(cutoff), style="scale")


# --------------------------------------------------------------------------
# Fig. 2: visibility scatter per error level
# --------------------------------------------------------------------------


def scatter_claims(
    scatter: pd.DataFrame, *, levels: Mapping[str, float], tolerance_dex: float, comparable_factor: float
) -> list[Claim]:
    """Fig. 2: error levels give ~1 %, ~10 %, ~100 % scatter, comparable across error types.

    Parameters
    ----------
    scatter : DataFrame
        ``results/metrics/redundancy.csv``: columns ``type``, ``level``,
        ``scatter`` (median over frequency of the relative scatter).
    levels : mapping
        Level name -> the paper's scatter (fraction), e.g. ``{"low": 0.01}``.
    tolerance_dex : float
        The largest per-type scatter of a level must lie within this many
        decades of the paper's value ("~1 %").
    comparable_factor : float
        Within a level, the largest and smallest per-type scatter differ by
        less than this factor ("comparable").
    """
    out = []
    for level, paper in levels.items():
        rows = scatter[scatter["level"] == level]
        kw = dict(
            claim=f"fig2_{level}_level",
            source="Sec. 2.1, Fig. 2",
            statement=f"{level.capitalize()} errors make nominally redundant 14.6 m visibilities scatter by about "
            f"{100 * paper:g} %, and the three error types by comparable amounts.",
            quantity="relative scatter std(V)/|V_red| per type (position, beamsize, pointing), median over frequency",
            criterion=f"largest within {tolerance_dex:g} dex of {100 * paper:g} %; "
            f"largest/smallest < {comparable_factor:g}",
        )
        out.append(
            _guard(
                lambda rows=rows, paper=paper, kw=kw: _scatter_claim(rows, paper, tolerance_dex, comparable_factor, kw),
                **kw,
            )
        )
    return out


def _scatter_claim(rows: pd.DataFrame, paper: float, tol: float, factor: float, kw: dict[str, str]) -> Claim:
    if rows.empty:
        raise _Missing("no scatter rows for this level")
    by_type = rows.sort_values("type").set_index("type")["scatter"].astype(float)
    top, bottom = float(by_type.max()), float(by_type.min())
    ok = abs(math.log10(top / paper)) <= tol and top / bottom < factor
    value = ", ".join(f"{t} {100 * v:.2f} %" for t, v in by_type.items())
    return Claim(value=value, holds=bool(ok), **kw)


# --------------------------------------------------------------------------
# EoR-window claims (window.csv)
# --------------------------------------------------------------------------


class _Window:
    """Seed-averaged window metrics looked up by scenario."""

    def __init__(self, window: pd.DataFrame) -> None:
        keys = ["array", "beam", "errors", "cut", "noise", "gains"]
        cols = ["f_clean_1", "f_clean_0.1", "f_clean_lowk_1"]
        window = window.assign(**{k: v for k, v in (("noise", "none"), ("gains", "smooth")) if k not in window})
        window = paper_field_rows(window)
        self.mean = window.groupby(keys)[cols].mean() if not window.empty else pd.DataFrame(columns=cols)

    def get(
        self,
        column: str,
        *,
        array: str = "hera",
        beam: str = "airy",
        errors: str = "fiducial",
        cut: str = "nocut",
        noise: str = "none",
        gains: str = "smooth",
    ) -> float:
        key = (array, beam, errors, cut, noise, gains)
        if key not in self.mean.index:
            raise _Missing(f"{'_'.join(key)} not in window.csv")
        return float(self.mean.loc[key, column])


def window_claims(window: pd.DataFrame, *, thresholds: Mapping[str, Any], cutoffs: Sequence[float]) -> list[Claim]:
    """The power-spectrum claims of Sec. 3 and 4, from ``window.csv``.

    Parameters
    ----------
    window : DataFrame
        ``results/metrics/window.csv``.
    thresholds : mapping
        The ``claims`` config section (keys ``window_drop``, ``lowk_empty``,
        ``recover``, ``low_like_none``, ``gaussian_clean``).
    cutoffs : sequence of float
        The calibration cutoffs run (``calibration.cutoffs``).
    """
    w = _Window(window)
    t = thresholds
    cuts = [f"cut{int(c)}" if float(c).is_integer() else f"cut{float(c):g}" for c in sorted(cutoffs)]
    specs = [
        _claim_fiducial_window(w, t),
        _claim_fiducial_lowk(w, t),
        _claim_short_cutoffs_recover(w, t),
        _claim_looser_worse(w, cuts),
        *[_claim_low_like_none(w, t, kind) for kind in ("position", "beamsize", "pointing")],
        *[_claim_high_worst(w, kind) for kind in ("position", "beamsize", "pointing")],
        _claim_bigger_arrays_worse(w),
        _claim_gaussian_hides_wedge(w, t),
        *[_claim_ripple_collapses(w, t, name) for name in t.get("ripple_gains", [])],
    ]
    return [_guard(make, **kw) for make, kw in specs]


def _claim_fiducial_window(w: _Window, t: Mapping[str, Any]):
    kw = dict(
        claim="fiducial_nocut_contaminates_window",
        source="Sec. 3.1, Fig. 6",
        statement="Fiducial antenna errors, calibrated with every baseline, leak foreground power into the EoR window.",
        quantity="f_clean_1: no errors, fiducial errors (hera, airy, nocut)",
        criterion=f"fiducial lower by at least {t['window_drop']:g}",
    )

    def make() -> Claim:
        none, fid = w.get("f_clean_1", errors="none"), w.get("f_clean_1")
        return Claim(value=_fmts([none, fid]), holds=none - fid >= float(t["window_drop"]), **kw)

    return make, kw


def _claim_fiducial_lowk(w: _Window, t: Mapping[str, Any]):
    kw = dict(
        claim="fiducial_nocut_empties_lowk",
        source="Sec. 3.1, Fig. 6",
        statement="With fiducial errors and no cutoff the bottom-left corner of the window, where the signal-to-noise "
        "is highest, becomes dominated by foreground bias.",
        quantity="f_clean_lowk_1: no errors, fiducial errors (hera, airy, nocut)",
        criterion=f"fiducial at most {t['lowk_empty']:g} of the no-error value",
    )

    def make() -> Claim:
        none, fid = w.get("f_clean_lowk_1", errors="none"), w.get("f_clean_lowk_1")
        return Claim(value=_fmts([none, fid]), holds=fid <= float(t["lowk_empty"]) * none, **kw)

    return make, kw


def _claim_short_cutoffs_recover(w: _Window, t: Mapping[str, Any]):
    kw = dict(
        claim="short_cutoffs_recover_lowk",
        source="Sec. 3.2, Fig. 11",
        statement="The 3x and 6x cutoffs perform alike and bring the low-k corner back close to the error-free case.",
        quantity="f_clean_lowk_1: none, nocut, cut3, cut6; share of the loss recovered by cut3, cut6",
        criterion=f"cut3 and cut6 each recover at least {t['recover']:g} of (none - nocut)",
    )

    def make() -> Claim:
        none, nocut = w.get("f_clean_lowk_1", errors="none"), w.get("f_clean_lowk_1")
        c3, c6 = w.get("f_clean_lowk_1", cut="cut3"), w.get("f_clean_lowk_1", cut="cut6")
        lost = none - nocut
        shares = [(c - nocut) / lost if lost > 0 else math.nan for c in (c3, c6)]
        ok = lost > 0 and min(shares) >= float(t["recover"])
        return Claim(value=f"{_fmts([none, nocut, c3, c6])}; recovered {_fmts(shares)}", holds=bool(ok), **kw)

    return make, kw


def _claim_looser_worse(w: _Window, cuts: Sequence[str]):
    looser = [c for c in cuts if weighting_length(c) >= 6] + ["nocut"]
    kw = dict(
        claim="looser_cutoffs_progressively_worse",
        source="Sec. 3.2, Fig. 11",
        statement="Beyond 6x, each looser cutoff leaves more of the window, and of its low-k corner, biased above the "
        "signal; no cutoff is worst.",
        quantity=f"f_clean_1 and f_clean_lowk_1 for {', '.join(looser)}",
        criterion="both non-increasing from cut to cut, strictly lower at nocut than at 6x",
    )

    def make() -> Claim:
        f1 = [w.get("f_clean_1", cut=c) for c in looser]
        lk = [w.get("f_clean_lowk_1", cut=c) for c in looser]
        mono = all(np.diff(f1) <= 1e-12) and all(np.diff(lk) <= 1e-12)
        ok = mono and f1[-1] < f1[0] and lk[-1] < lk[0]
        return Claim(value=f"f_clean_1 {_fmts(f1)}; lowk {_fmts(lk)}", holds=bool(ok), **kw)

    return make, kw


def _claim_low_like_none(w: _Window, t: Mapping[str, Any], kind: str):
    kw = dict(
        claim=f"{kind}_low_like_none",
        source="Sec. 3.1, Fig. 7",
        statement=f"Low {kind} errors barely change the power spectrum compared with no errors.",
        quantity=f"f_clean_1 and f_clean_lowk_1: none, {kind}-low (nocut)",
        criterion=f"both within {t['low_like_none']:g}",
    )

    def make() -> Claim:
        vals = [w.get(c, errors=e) for e in ("none", f"{kind}-low") for c in ("f_clean_1", "f_clean_lowk_1")]
        ok = abs(vals[0] - vals[2]) <= float(t["low_like_none"]) and abs(vals[1] - vals[3]) <= float(t["low_like_none"])
        return Claim(value=_fmts(vals), holds=bool(ok), **kw)

    return make, kw


def _claim_high_worst(w: _Window, kind: str):
    kw = dict(
        claim=f"{kind}_high_worst",
        source="Sec. 3.1, Fig. 7",
        statement=f"Raising the {kind} error level from low to fiducial to high contaminates more and more of the "
        "window.",
        quantity=f"f_clean_1 for {kind}-low, -fiducial, -high (nocut)",
        criterion="low >= fiducial > high",
    )

    def make() -> Claim:
        vals = [w.get("f_clean_1", errors=f"{kind}-{lvl}") for lvl in ("low", "fiducial", "high")]
        return Claim(value=_fmts(vals), holds=bool(vals[0] >= vals[1] > vals[2]), **kw)

    return make, kw


def _claim_bigger_arrays_worse(w: _Window):
    kw = dict(
        claim="bigger_arrays_worse",
        source="Sec. 3.1, Fig. 8",
        statement="With the same fiducial errors, a core with longer baselines leaks more foreground power into the "
        "window: the double-spaced core is worst, the half-spaced one best.",
        quantity="f_clean_1 for half, hera, double (fiducial, nocut)",
        criterion="half > hera > double",
    )

    def make() -> Claim:
        vals = [w.get("f_clean_1", array=a) for a in ("half", "hera", "double")]
        return Claim(value=_fmts(vals), holds=bool(vals[0] > vals[1] > vals[2]), **kw)

    return make, kw


def _claim_gaussian_hides_wedge(w: _Window, t: Mapping[str, Any]):
    kw = dict(
        claim="gaussian_beam_hides_wedge",
        source="Sec. 3, Fig. 4",
        statement="A Gaussian beam with the Airy beam's FWHM suppresses the far-off sources, so that with perfect "
        "calibration almost no foreground power reaches the window.",
        quantity="f_clean_1: gaussian, airy (no errors, nocut)",
        criterion=f"gaussian at least {t['gaussian_clean']:g} and above airy",
    )

    def make() -> Claim:
        gauss, airy = w.get("f_clean_1", beam="gaussian", errors="none"), w.get("f_clean_1", errors="none")
        return Claim(value=_fmts([gauss, airy]), holds=bool(gauss >= float(t["gaussian_clean"]) and gauss > airy), **kw)

    return make, kw


def _claim_ripple_collapses(w: _Window, t: Mapping[str, Any], name: str):
    kw = dict(
        claim=f"gain_{name}_collapses_lowk",
        source="Sec. 2.3",
        statement="Small-scale spectral structure in the gains above about 0.1 % is enough to contaminate the EoR "
        "window badly, even without antenna errors.",
        quantity=f"f_clean_lowk_1: smooth gains, gains '{name}' (no antenna errors, nocut)",
        criterion=f"'{name}' at most {t.get('ripple_collapse', 0.5):g} of the smooth-gain value",
    )

    def make() -> Claim:
        smooth, ripple = w.get("f_clean_lowk_1", errors="none"), w.get("f_clean_lowk_1", errors="none", gains=name)
        return Claim(value=_fmts([smooth, ripple]), holds=bool(ripple <= float(t["ripple_collapse"]) * smooth), **kw)

    return make, kw


# --------------------------------------------------------------------------
# Gain-error spectral structure (Figs. 3 and 10)
# --------------------------------------------------------------------------


def gain_claims(gains: pd.DataFrame, *, thresholds: Mapping[str, Any]) -> list[Claim]:
    """Figs. 3 and 10: spectral structure of the gain errors grows with array size and cutoff.

    Parameters
    ----------
    gains : DataFrame
        ``results/metrics/gains.csv``: columns ``array, beam, errors, seed,
        cut, rms_gain_error, frac_high_delay`` (fiducial errors, Airy beam).
    thresholds : mapping
        The ``claims`` config section (``gain_delay`` for the statement,
        ``gain_rms_range``).
    """
    mean = gains.groupby(["array", "cut"])[["rms_gain_error", "frac_high_delay"]].mean()
    delay_ns = 1e9 * float(thresholds["gain_delay"])

    def get(array: str, cut: str, column: str) -> float:
        if (array, cut) not in mean.index:
            raise _Missing(f"{array}_airy_fiducial_{cut} not in gains.csv")
        return float(mean.loc[(array, cut), column])

    quantity = f"median over antennas of the fraction of gain-error power above {delay_ns:g} ns"
    arrays_kw = dict(
        claim="gain_structure_grows_with_array",
        source="Sec. 2.3, Fig. 3",
        statement="Gain errors have more fine spectral structure in the larger core and least in the smaller one.",
        quantity=f"{quantity}: half, hera, double (nocut)",
        criterion="half < hera < double",
    )

    def arrays() -> Claim:
        vals = [get(a, "nocut", "frac_high_delay") for a in ("half", "hera", "double")]
        return Claim(value=_fmts(vals), holds=bool(vals[0] < vals[1] < vals[2]), **arrays_kw)

    cuts = sorted({c for a, c in mean.index if a == "hera"}, key=weighting_order)
    cuts_kw = dict(
        claim="gain_structure_grows_with_cutoff",
        source="Sec. 3.2, Fig. 10",
        statement="The tighter the cutoff, the less spectral structure in the gain errors.",
        quantity=f"{quantity}: hera, {', '.join(cuts)}",
        criterion="non-decreasing with the cutoff, and lower at the smallest cutoff than at nocut",
    )

    def by_cut() -> Claim:
        if len(cuts) < 2 or "nocut" not in cuts:
            raise _Missing("hera needs at least one cutoff and nocut in gains.csv")
        vals = [get("hera", c, "frac_high_delay") for c in cuts]
        return Claim(value=_fmts(vals), holds=bool(all(np.diff(vals) >= 0) and vals[0] < vals[-1]), **cuts_kw)

    lo, hi = (float(x) for x in thresholds["gain_rms_range"])
    rms_kw = dict(
        claim="gains_inaccurate_but_smooth",
        source="Sec. 4",
        statement="The calibrated gains are wrong at the 1-10 % level even where the window stays clean: the "
        "errors are contained (kept spectrally smooth), not removed.",
        quantity="rms |g/g_true - 1| over antennas and frequency: hera, each cutoff and nocut",
        criterion=f"every value in [{lo:g}, {hi:g}]",
    )

    def rms() -> Claim:
        vals = [get("hera", c, "rms_gain_error") for c in cuts]
        if not vals:
            raise _Missing("no hera rows in gains.csv")
        return Claim(value=_fmts(vals), holds=bool(all(lo <= v <= hi for v in vals)), **rms_kw)

    return [_guard(arrays, **arrays_kw), _guard(by_cut, **cuts_kw), _guard(rms, **rms_kw)]


# --------------------------------------------------------------------------
# all together
# --------------------------------------------------------------------------


def evaluate_claims(
    *,
    cutoffs: pd.DataFrame,
    window: pd.DataFrame,
    scatter: pd.DataFrame,
    gains: pd.DataFrame,
    config: Mapping[str, Any],
) -> list[Claim]:
    """Every claim, in the paper's order.

    Parameters
    ----------
    cutoffs, window, scatter, gains : DataFrame
        The results tables (``cutoffs.csv``, ``window.csv``,
        ``redundancy.csv``, ``gains.csv``).
    config : mapping
        The resolved config; its ``claims`` section holds the thresholds,
        ``calibration.cutoffs`` the cutoffs run.
    """
    t = config["claims"]
    out = [table2_claim(cutoffs, t["table2"], decimals=int(t["gain_error_decimals"]))]
    out += scatter_claims(
        scatter,
        levels=t["fig2_levels"],
        tolerance_dex=float(t["fig2_tolerance_dex"]),
        comparable_factor=float(t["fig2_comparable_factor"]),
    )
    out += gain_claims(gains, thresholds=t)
    out += window_claims(window, thresholds=t, cutoffs=config["calibration"]["cutoffs"])
    return out


def claims_table(claims: Sequence[Claim]) -> pd.DataFrame:
    """The claims as the table of ``claims.csv`` (``holds`` as ``true``/``false``).

    Statements are sentences with their commas; the CSV writer quotes the
    fields that hold one, so read the file with a CSV reader
    (``pandas.read_csv``, :mod:`csv`), not by splitting lines at commas.
    """
    df = pd.DataFrame([asdict(c) for c in claims], columns=list(CLAIM_COLUMNS))
    for column in CLAIM_COLUMNS[:-1]:
        df[column] = df[column].astype(str)
    df["holds"] = df["holds"].map(lambda b: "true" if b else "false")
    return df


def claims_markdown(table: pd.DataFrame, *, title: str = "Claims of Orosz et al. (2019) tested on this run") -> str:
    """A Markdown rendering of :func:`claims_table` with a one-line summary."""
    n_ok = int((table["holds"] == "true").sum())
    lines = [f"# {title}", "", f"{n_ok} of {len(table)} claims hold.", ""]
    cols = ["claim", "source", "statement", "value", "criterion", "holds"]
    lines.append("| " + " | ".join(cols) + " |")
    lines.append("|" + "---|" * len(cols))
    for row in table.to_dict("records"):
        lines.append("| " + " | ".join(str(row[c]).replace("|", "/") for c in cols) + " |")
    return "\n".join(lines) + "\n"
