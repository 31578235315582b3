# Figures 1-12 of the paper, one rule each, all drawn by workflow/scripts/figure.py.


def _files(kind, scenarios):
    if kind == "vis":
        return [f"results/vis/{sc.vis_stem}.nc" for sc in scenarios]
    return [f"results/{kind}/{sc.stem}.nc" for sc in scenarios]


SIGNAL = ["results/signal/eor21.nc"]
FIGURE_INPUTS = {
    "fig01_layout": {"layout": ["results/layout/hera.nc"]},
    "fig02_redundancy_scatter": {"vis": _files("vis", FIGS["fig02"])},
    "fig03_gain_errors_arrays": {"vis": _files("vis", FIGS["fig03"]), "cal": _files("cal", FIGS["fig03"])},
    "fig04_beams": {"pspec": _files("pspec", FIGS["fig04"]), "signal": SIGNAL},
    "fig05_signal": {"pspec": _files("pspec", FIGS["fig04"][1:]), "signal": SIGNAL},
    "fig06_fiducial": {"pspec": _files("pspec", FIGS["fig06"]), "signal": SIGNAL},
    "fig07_error_grid": {"pspec": _files("pspec", FIGS["fig07"]), "signal": SIGNAL},
    "fig08_array_sizes": {"pspec": _files("pspec", FIGS["fig08"]), "signal": SIGNAL},
    "fig09_redundancy": {"layout": ["results/layout/hera.nc"]},
    "fig10_gain_errors_cutoffs": {"vis": _files("vis", FIGS["fig10"][:1]), "cal": _files("cal", FIGS["fig10"])},
    "fig11_cutoffs": {"pspec": _files("pspec", FIGS["fig11"]), "signal": SIGNAL},
    "fig12_cutoff_comparison": {"pspec": _files("pspec", FIGS["fig12"]), "signal": SIGNAL},
}

for _name, _inputs in FIGURE_INPUTS.items():

    rule:
        name:
            _name
        input:
            code=code("plots/__init__.py", "plots/style.py", "plots/make.py", "plots/layout.py", "plots/visibility.py",
                      "plots/gains.py", "plots/pspec.py", "plots/signal.py", "layout.py", "redcal.py", "metrics.py",
                      "signal.py"),
            **_inputs,
        output:
            pdf=f"results/figures/{_name}.pdf",
            png=f"results/figures/{_name}.png",
        params:
            figure=_name,
            cutoffs=config["tables"]["cutoffs"],
            input_kinds=list(_inputs),
        log:
            f"results/logs/figures/{_name}.log",
        benchmark:
            f"results/benchmarks/figures/{_name}.tsv"
        resources:
            mem_mb=2000,
            runtime=5,
        conda:
            "../envs/nonred.yaml"
        script:
            "../scripts/figure.py"


rule figures:
    input:
        [f"results/figures/{name}.{ext}" for name in FIGURE_INPUTS for ext in ("pdf", "png")],
