# Tables 1 (error levels) and 2 (cutoff statistics of the HERA core).


rule table_cutoffs:
    input:
        code=code_of("table_cutoffs.py"),
        layout=R("layout/hera.nc"),
    output:
        csv=report(R("tables/cutoffs.csv"), caption="../report/cutoffs.rst", category="Tables"),
        tex=R("tables/cutoffs.tex"),
    params:
        cutoffs=config["tables"]["cutoffs"],
    log:
        R("logs/tables/cutoffs.log"),
    benchmark:
        R("benchmarks/tables/cutoffs.tsv")
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/table_cutoffs.py"


rule table_errors:
    input:
        code=code_of("table_errors.py"),
    output:
        tex=R("tables/errors.tex"),
    params:
        levels=config["errors"],
    log:
        R("logs/tables/errors.log"),
    benchmark:
        R("benchmarks/tables/errors.tsv")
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
