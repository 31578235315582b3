# The paper's claims, tested on this run (results/claims.csv and claims.md).


rule redundancy_metrics:
    input:
        code=code_of("redundancy_metrics.py"),
        layout=R("layout/hera.nc"),
        vis=_files("vis", FIGS["fig02"]),
    output:
        R("metrics/redundancy.csv"),
    log:
        R("logs/metrics/redundancy.log"),
    benchmark:
        R("benchmarks/metrics/redundancy.tsv")
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/redundancy_metrics.py"


rule gain_metrics:
    input:
        code=code_of("gain_metrics.py"),
        vis=[R(f"vis/{sc.vis_stem}.nc") for sc in GAIN_SCENARIOS],
        cal=[R(f"cal/{sc.cal_stem}.nc") for sc in GAIN_SCENARIOS],
    output:
        R("metrics/gains.csv"),
    params:
        scenarios=[sc.as_dict() for sc in GAIN_SCENARIOS],
        delay_min=config["claims"]["gain_delay"],
    log:
        R("logs/metrics/gains.log"),
    benchmark:
        R("benchmarks/metrics/gains.tsv")
    resources:
        mem_mb=2000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/gain_metrics.py"


rule claims:
    input:
        code=code_of("claims.py"),
        cutoffs=R("tables/cutoffs.csv"),
        window=R("metrics/window.csv"),
        scatter=R("metrics/redundancy.csv"),
        gains=R("metrics/gains.csv"),
    output:
        csv=report(R("claims.csv"), category="Claims", caption=f"../../{RESULTS}/report/captions/claims.rst"),
        md=R("claims.md"),
    params:
        claims=config["claims"],
        cutoffs=config["calibration"]["cutoffs"],
    log:
        R("logs/claims.log"),
    benchmark:
        R("benchmarks/claims.tsv")
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/claims.py"


rule captions:
    input:
        code=code_of("captions.py"),
        window=R("metrics/window.csv"),
        cutoffs=R("tables/cutoffs.csv"),
        scatter=R("metrics/redundancy.csv"),
        gains=R("metrics/gains.csv"),
        claims=R("claims.csv"),
        vis=_files("vis", FIGS["fig05"]),  # the error-free HERA core (airy, no cutoff)
    output:
        # the figures whose captions this rule writes (nonred.figures: the paper's and the poly beam's)
        figures=[R(f"report/captions/{fig.name}.rst") for fig in FIGURES if fig.captions == "captions"],
        claims=R("report/captions/claims.rst"),
    params:
        seed=config["figure_seed"],
    log:
        R("logs/report/captions.log"),
    benchmark:
        R("benchmarks/report/captions.tsv")
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/captions.py"
