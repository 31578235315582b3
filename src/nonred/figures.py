"""The registry of figures: every figure the pipeline draws, declared once.

A figure is one :class:`Figure` in :data:`FIGURES`: its id (``fig06``) and
title (its file name is ``{id}_{title}``, ``results/figures/fig06_fiducial.pdf``),
the target that builds it, and the kinds of file it reads. Everything else
is keyed by the id or read from here:

- the figure rules (``workflow/rules/figures.smk``, and the study's in
  ``workflow/rules/study.smk``) and the targets ``all``, ``poly``,
  ``diffuse`` and ``study`` take their figures from :func:`figure_names`;
- the inputs: the files of each kind of :data:`KINDS`; ``vis``, ``cal`` and
  ``pspec`` are those of the figure's scenarios, ``figure_scenarios(config)[id]``
  (:func:`nonred.config.figure_scenarios`);
- the drawing: the builder of the id in :mod:`nonred.report.plots.make`;
- the caption: the caption rule of the figure's target (:attr:`Figure.captions`)
  writes it from the id's text in :mod:`nonred.report.captions`;
- the report's category (:attr:`Figure.category`).

``tests/test_registry.py`` checks that every figure has its builder, its
caption and (where it reads scenario files) its scenarios, and that nothing
is drawn or captioned that the registry does not list.

Adding a figure: one entry here, its builder in ``report/plots/make.py`` and
its caption text in ``report/captions.py`` (and its scenarios in
:func:`nonred.config.figure_scenarios` if it reads vis, cal or pspec files).

This module is a leaf: it imports nothing from the package.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Figure",
    "FIGURES",
    "FIGURE",
    "BY_KEY",
    "KINDS",
    "SCENARIO_KINDS",
    "TARGETS",
    "figure_keys",
    "figure_names",
    "named",
]

#: The targets that build figures: ``all`` (the paper's, the default target), ``poly`` (the poly beam's
#: Figs. 2 and 7), ``diffuse`` (Figs. 6 and 11 with the diffuse sky) and ``study`` (the weighting study).
TARGETS = ("all", "poly", "diffuse", "study")

#: The kinds of input file: the layout, the scenarios' vis, cal and pspec files, the 21 cm signal, and the
#: study's window and optimum tables.
KINDS = ("layout", "vis", "cal", "pspec", "signal", "window", "optimum")

#: The kinds whose files are the figure's scenarios' (``figure_scenarios(config)[id]``).
SCENARIO_KINDS = ("vis", "cal", "pspec")

#: The rule that writes the captions of each target's figures.
_CAPTIONS = {"all": "captions", "poly": "captions", "diffuse": "diffuse_captions", "study": "study_captions"}


@dataclass(frozen=True)
class Figure:
    """One figure.

    Attributes
    ----------
    key : str
        Its id (``fig06``, ``fig02p``): the key of its builder, caption text and scenarios.
    title : str
        The rest of its file name (``fiducial``).
    target : str
        One of :data:`TARGETS`.
    inputs : tuple of str
        The kinds of file it reads (:data:`KINDS`), in the order the rule lists them.
    """

    key: str
    title: str
    target: str
    inputs: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.target not in TARGETS:
            raise ValueError(f"figure {self.key}: target {self.target!r} is not one of {TARGETS}")
        bad = [k for k in self.inputs if k not in KINDS]
        if bad:
            raise ValueError(f"figure {self.key}: input kinds {bad} are not among {KINDS}")

    @property
    def name(self) -> str:
        """The file name's stem: ``{key}_{title}`` (``fig06_fiducial``)."""
        return f"{self.key}_{self.title}"

    @property
    def category(self) -> str:
        """Its category in the Snakemake report."""
        return "Study" if self.target == "study" else "Figures of the paper"

    @property
    def captions(self) -> str:
        """The rule that writes its caption."""
        return _CAPTIONS[self.target]

    @property
    def reads_scenarios(self) -> bool:
        """Whether it reads the files of its scenarios (vis, cal or pspec)."""
        return any(k in SCENARIO_KINDS for k in self.inputs)


_LAYOUT, _VIS, _VIS_CAL = ("layout",), ("vis",), ("vis", "cal")
_PSPEC, _STUDY = ("pspec", "signal"), ("window", "optimum")

#: Every figure, in the order of its target's rules and lists.
FIGURES: tuple[Figure, ...] = (
    # the paper's Figs. 1-12 (target all)
    Figure("fig01", "layout", "all", _LAYOUT),
    Figure("fig02", "redundancy_scatter", "all", _VIS),
    Figure("fig03", "gain_errors_arrays", "all", _VIS_CAL),
    Figure("fig04", "beams", "all", _PSPEC),
    Figure("fig05", "signal", "all", _PSPEC),
    Figure("fig06", "fiducial", "all", _PSPEC),
    Figure("fig07", "error_grid", "all", _PSPEC),
    Figure("fig08", "array_sizes", "all", _PSPEC),
    Figure("fig09", "redundancy", "all", _LAYOUT),
    Figure("fig10", "gain_errors_cutoffs", "all", _VIS_CAL),
    Figure("fig11", "cutoffs", "all", _PSPEC),
    Figure("fig12", "cutoff_comparison", "all", _PSPEC),
    # beyond the paper: Figs. 6 and 11 on GLEAM plus the diffuse sky
    Figure("fig06d", "fiducial_diffuse", "diffuse", _PSPEC),
    Figure("fig11d", "cutoffs_diffuse", "diffuse", _PSPEC),
    # beyond the paper: Figs. 2 and 7 for the poly beam's perturbations (not in window.csv)
    Figure("fig02p", "redundancy_scatter_poly", "poly", _VIS),
    Figure("fig07p", "error_grid_poly", "poly", _PSPEC),
    # beyond the paper: the weighting study, drawn from its window and optimum tables
    Figure("fig13", "weighting_curves", "study", _STUDY),
    Figure("fig14", "optimum_vs_level", "study", _STUDY),
    Figure("fig15", "optimum_fields_gains", "study", _STUDY),
    Figure("fig16", "practice", "study", _STUDY),  # HERA's practice: smoothed solutions, the delay filter
    Figure("fig17", "beams", "study", _STUDY),  # HERA's fitted beam and its per-antenna perturbations
    Figure("fig18", "diffuse", "study", _STUDY),  # the diffuse Galactic sky
    Figure("fig19", "answer", "study", _STUDY),  # the answer for HERA: every axis on, each off in turn
)

#: Figure name (``fig06_fiducial``) -> figure.
FIGURE: dict[str, Figure] = {f.name: f for f in FIGURES}

#: Figure id (``fig06``) -> figure.
BY_KEY: dict[str, Figure] = {f.key: f for f in FIGURES}


def named(texts: dict[str, str]) -> dict[str, str]:
    """``texts`` keyed by figure id, keyed by figure name instead (``fig06`` -> ``fig06_fiducial``)."""
    return {BY_KEY[key].name: text for key, text in texts.items()}


def figure_keys(*targets: str) -> tuple[str, ...]:
    """The ids of the figures of ``targets`` (all figures when none is given), in registry order."""
    return tuple(f.key for f in FIGURES if not targets or f.target in targets)


def figure_names(*targets: str) -> list[str]:
    """The names of the figures of ``targets`` (all figures when none is given), in registry order."""
    return [f.name for f in FIGURES if not targets or f.target in targets]
