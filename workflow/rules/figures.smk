# The figures of the registry nonred.figures.FIGURES but the study's (study.smk): the paper's Figs. 1-12 (target
# all) and those beyond it of targets poly and diffuse, one rule each, all drawn by workflow/scripts/figure.py.


for _name, _inputs in FIGURE_INPUTS.items():

    rule:
        name:
            _name
        input:
            code=code_of("figure.py"),
            **_inputs,
        output:
            pdf=R(f"figures/{_name}.pdf"),
            png=report(R(f"figures/{_name}.png"), caption=f"../../{RESULTS}/report/captions/{_name}.rst",
                       category=FIGURE[_name].category),
        params:
            figure=_name,
            cutoffs=config["tables"]["cutoffs"],
            input_kinds=list(_inputs),
        log:
            R(f"logs/figures/{_name}.log"),
        benchmark:
            R(f"benchmarks/figures/{_name}.tsv")
        resources:
            mem_mb=2000,
            runtime=5,
        conda:
            "../envs/nonred.yaml"
        script:
            "../scripts/figure.py"


rule figures:
    input:
        [R(f"figures/{name}.{ext}") for name in PAPER_FIGURES for ext in ("pdf", "png")],


# Figs. 2 and 7 for the poly beam's perturbations (beyond the paper; `snakemake -c2 poly`).
rule poly:
    input:
        [R(f"figures/{name}.{ext}") for name in POLY_FIGURES for ext in ("pdf", "png")],
