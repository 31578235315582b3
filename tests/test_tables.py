"""Tables 1 and 2."""

import pytest

from nonred.instrument.layout import build_layout
from nonred.report.tables import cutoff_table, cutoff_table_latex, errors_table_latex


@pytest.fixture(scope="module")
def table(hera_layout):
    return cutoff_table(hera_layout, [3, 6, 9, 12, 15])


def test_table2_rows(table):
    assert table["cutoff"].tolist() == ["minimum", "3", "6", "9", "12", "15", "none"]
    assert table["n_bl"].tolist() == [2545, 4595, 14362, 27105, 39075, 47167, 51040]
    assert table["n_group"].tolist() == [27, 45, 189, 435, 751, 1086, 1501]
    assert [round(x, 3) for x in table["median_gain_error"]] == [0.246, 0.183, 0.107, 0.079, 0.065, 0.058, 0.057]
    assert [round(x, 1) for x in table["pct_bl"]][:2] == [5.0, 9.0]
    assert [round(x) for x in table["pct_bl"]][2:] == [28, 53, 77, 92, 100]
    assert [round(x, 1) for x in table["pct_group"]][:3] == [1.8, 3.0, 12.6]


def test_table2_latex(table):
    tex = cutoff_table_latex(table)
    assert "2{,}545 (5.0\\%)" in tex
    assert "14{,}362 (28\\%)" in tex
    assert "0.246" in tex and "No cutoff" in tex


def test_table_rejects_cutoff_below_minimum():
    with pytest.raises(ValueError, match="below the minimum calibratable cutoff 2.3094"):
        cutoff_table(build_layout(4, 14.6), [2])


def test_table1_latex():
    levels = {
        "position": {"low": 0.004, "fiducial": 0.02, "high": 0.1},
        "beamsize": {"low": 0.02, "fiducial": 0.1, "high": 0.5},
        "pointing": {"low": 0.04, "fiducial": 0.2, "high": 1.0},
    }
    tex = errors_table_latex(levels)
    assert "Fiducial & 0.02 & 0.1 & 0.2" in tex
    assert "Low & 0.004 & 0.02 & 0.04" in tex


def test_paper_macros():
    import pandas as pd

    from nonred.report.manuscript import macro_name, paper_macros

    assert macro_name("fclean", "hera", "airy", "position-low", "cut12") == "FcleanHeraAiryPositionLowCutOneTwo"
    window = pd.DataFrame(
        [
            {
                "array": "hera",
                "beam": "airy",
                "errors": "fiducial",
                "seed": 1,
                "cut": "cut6",
                "n_window": 10,
                "f_clean_1": 0.456,
                "f_clean_0.1": 0.2,
                "f_clean_lowk_1": 0.9,
            },
            {
                "array": "hera",
                "beam": "airy",
                "errors": "fiducial",
                "seed": 2,
                "cut": "cut6",
                "n_window": 10,
                "f_clean_1": 0.1,
                "f_clean_0.1": 0.0,
                "f_clean_lowk_1": 0.1,
            },
        ]
    )
    cutoffs = pd.DataFrame([{"cutoff": "minimum", "median_gain_error": 0.24638}])
    tex = paper_macros(window, cutoffs, seed=1, sky_origin="50% of S_151 & dN/dS ∝ S^-3.1")
    assert "\\newcommand{\\FcleanHeraAiryFiducialCutSix}{46}" in tex
    assert "\\newcommand{\\FcleanlowkHeraAiryFiducialCutSix}{90}" in tex
    assert "\\newcommand{\\FcleantenthHeraAiryFiducialCutSix}{20}" in tex
    assert "\\newcommand{\\GainnoiseMinimum}{0.246}" in tex
    assert r"50\% of S\_151 \& dN/dS $\propto$ S\^{}-3.1" in tex
    assert "{10}" not in tex  # seed 2 is not quoted
