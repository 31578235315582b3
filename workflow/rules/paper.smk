# The manuscript (not part of the default target): needs latexmk and TeX Live.


rule paper:
    input:
        tex="paper/ms.tex",
        macros="results/paper/numbers.tex",
        claims="results/paper/claims.tex",
        study="results/paper/study.tex",
        study_figures=[f"results/figures/{name}.pdf" for name in STUDY_FIGURES],
        tables=rules.tables.input,
        figures=rules.figures.input,
    output:
        "paper/ms.pdf",
    log:
        "results/logs/paper/ms.log",
    benchmark:
        "results/benchmarks/paper/ms.tsv"
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    shell:
        "cd paper && latexmk -pdf -interaction=nonstopmode -halt-on-error ms.tex > ../{log} 2>&1"


rule paper_numbers:
    input:
        code=code("manuscript.py", "metrics.py", "study.py"),
        window="results/metrics/window.csv",
        cutoffs="results/tables/cutoffs.csv",
        catalog="results/sky/catalog.nc",
        claims="results/claims.csv",
        vis=_files("vis", [sc for sc in FIGS["fig06"] if sc.errors == "none"]),
        optimum="results/study/optimum.csv",
        study_window="results/study/window.csv",
    output:
        numbers="results/paper/numbers.tex",
        claims="results/paper/claims.tex",
        study="results/paper/study.tex",
        study_table="results/paper/study_table.tex",
    params:
        seed=config["figure_seed"],
    log:
        "results/logs/paper/numbers.log",
    benchmark:
        "results/benchmarks/paper/numbers.tsv"
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/paper_numbers.py"
