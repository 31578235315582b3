# The paper's claims, tested on this run (results/claims.csv and claims.md).


rule redundancy_metrics:
    input:
        code=code("metrics.py"),
        layout="results/layout/hera.nc",
        vis=_files("vis", FIGS["fig02"]),
    output:
        "results/metrics/redundancy.csv",
    log:
        "results/logs/metrics/redundancy.log",
    benchmark:
        "results/benchmarks/metrics/redundancy.tsv"
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/redundancy_metrics.py"


rule gain_metrics:
    input:
        code=code("metrics.py", "redcal"),
        vis=[f"results/vis/{sc.vis_stem}.nc" for sc in GAIN_SCENARIOS],
        cal=[f"results/cal/{sc.cal_stem}.nc" for sc in GAIN_SCENARIOS],
    output:
        "results/metrics/gains.csv",
    params:
        scenarios=[sc.as_dict() for sc in GAIN_SCENARIOS],
        delay_min=config["claims"]["gain_delay"],
    log:
        "results/logs/metrics/gains.log",
    benchmark:
        "results/benchmarks/metrics/gains.tsv"
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/gain_metrics.py"


rule claims:
    input:
        code=code("claims.py", "metrics.py"),
        cutoffs="results/tables/cutoffs.csv",
        window="results/metrics/window.csv",
        scatter="results/metrics/redundancy.csv",
        gains="results/metrics/gains.csv",
    output:
        csv=report("results/claims.csv", category="Claims", caption="../../results/report/captions/claims.rst"),
        md="results/claims.md",
    params:
        claims=config["claims"],
        cutoffs=config["calibration"]["cutoffs"],
    log:
        "results/logs/claims.log",
    benchmark:
        "results/benchmarks/claims.tsv"
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/claims.py"


rule captions:
    input:
        code=code("captions.py", "metrics.py"),
        window="results/metrics/window.csv",
        cutoffs="results/tables/cutoffs.csv",
        scatter="results/metrics/redundancy.csv",
        gains="results/metrics/gains.csv",
        claims="results/claims.csv",
        vis=_files("vis", FIGS["fig05"]),  # the error-free HERA core (airy, no cutoff)
    output:
        figures=[f"results/report/captions/{name}.rst" for name in PAPER_FIGURES + POLY_FIGURES],
        claims="results/report/captions/claims.rst",
    params:
        seed=config["figure_seed"],
    log:
        "results/logs/report/captions.log",
    benchmark:
        "results/benchmarks/report/captions.tsv"
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/captions.py"
