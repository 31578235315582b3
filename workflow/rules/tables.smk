# Tables 1 (error levels) and 2 (cutoff statistics of the HERA core).


rule table_cutoffs:
    input:
        code=code("layout.py", "tables.py"),
        layout="results/layout/hera.nc",
    output:
        csv=report("results/tables/cutoffs.csv", caption="../report/cutoffs.rst", category="Tables"),
        tex="results/tables/cutoffs.tex",
    params:
        cutoffs=config["tables"]["cutoffs"],
    log:
        "results/logs/tables/cutoffs.log",
    benchmark:
        "results/benchmarks/tables/cutoffs.tsv"
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/table_cutoffs.py"


rule table_errors:
    input:
        code=code("tables.py"),
    output:
        tex="results/tables/errors.tex",
    params:
        levels=config["errors"],
    log:
        "results/logs/tables/errors.log",
    benchmark:
        "results/benchmarks/tables/errors.tsv"
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/table_errors.py"


rule tables:
    input:
        rules.table_cutoffs.output,
        rules.table_errors.output,
