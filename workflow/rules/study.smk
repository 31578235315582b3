# The study beyond the paper: which weighting is best, against error level, noise, field and gain
# structure (`snakemake -c2 study`; config section `study`). One job per scenario simulates it in memory,
# calibrates every weighting, forms the power spectra and measures the window, keeping only the numbers (no vis
# file: the study's disk is its rows; `snakemake results/vis/<scenario>.nc` writes one scenario's data on request).
from nonred.names import SNAPSHOT_AXES_PATTERN, TRACK_AXES_PATTERN
from nonred.study.plan import study_plan, study_vis_tasks

STUDY_PLAN = study_plan(config)
STUDY_VIS = study_vis_tasks(STUDY_PLAN)
# The params of both study rules: what the simulation needs (as rule simulate's) and what the tasks need.
STUDY_PARAMS = dict(
    smoothing=config.get("smoothing") or {},
    filters=config.get("filters") or {},
    calibration={k: config["calibration"][k] for k in ("tol", "max_iter")},
    pspec=config["pspec"],
    aperture=config["beam"]["aperture"],
    metrics=config["metrics"],
    frequency=config["frequency"],
    beam=config["beam"],
    levels=config["errors"],
    gains=config["gains"],
    lat_deg=config["sky"]["lat_deg"],
    error_sets=config["error_sets"],
    poly_levels=config.get("poly_errors"),
    poly_outlier=config.get("poly_outlier"),
    axes=axis_params,
)
#: The study's figures (target study of the registry nonred.figures), drawn from its window and optimum tables.
STUDY_FIGURES = figure_names("study")


rule study_vis:
    wildcard_constraints:
        axes=SNAPSHOT_AXES_PATTERN,  # a track (`_track-{name}`): rule study_track
    input:
        code=code_of("study_vis.py"),
        layout=R("layout/{array}.nc"),
        catalog=R("sky/catalog.nc"),
        diffuse=diffuse_input,
        beam_file=uvbeam_input,
        signal=R("signal/eor21.nc"),
    output:
        R("study/rows/{array}_{beam}_{errors}_s{seed}{axes}.csv"),
    params:
        tasks=lambda wc: STUDY_VIS[f"{wc.array}_{wc.beam}_{wc.errors}_s{wc.seed}{wc.axes}"],
        **STUDY_PARAMS,
    log:
        R("logs/study/{array}_{beam}_{errors}_s{seed}{axes}.log"),
    benchmark:
        R("benchmarks/study/{array}_{beam}_{errors}_s{seed}{axes}.tsv")
    resources:
        mem_mb=3000,
        runtime=30,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/study_vis.py"


# A time track (`_track-{name}`, config `tracks`): its snapshots simulated and calibrated in memory, in two passes
# (gains, then power spectra with the smoothed gains); only the rows are written. Memory: one full-core snapshot
# (~1 GB, as study_vis), the gains, and the snapshots' noise-free data kept for pass 2 (82 MB each, at most 1 GiB:
# nonred.workflow.pipeline.TRACK_CACHE_BYTES; longer tracks simulate each snapshot again instead).
rule study_track:
    # the study's longest jobs (minutes each) start first, so that no core idles at the end of `-c2 study`
    priority: 1
    wildcard_constraints:
        axes=TRACK_AXES_PATTERN,
    input:
        code=code_of("study_track.py"),
        layout=R("layout/{array}.nc"),
        catalog=R("sky/catalog.nc"),
        diffuse=diffuse_input,
        beam_file=uvbeam_input,
        signal=R("signal/eor21.nc"),
    output:
        R("study/rows/{array}_{beam}_{errors}_s{seed}{axes}.csv"),
    params:
        tasks=lambda wc: STUDY_VIS[f"{wc.array}_{wc.beam}_{wc.errors}_s{wc.seed}{wc.axes}"],
        **STUDY_PARAMS,
    log:
        R("logs/study/{array}_{beam}_{errors}_s{seed}{axes}.log"),
    benchmark:
        R("benchmarks/study/{array}_{beam}_{errors}_s{seed}{axes}.tsv")
    resources:
        mem_mb=3000,
        runtime=lambda wc: 10 * len(axis_params(wc)["track"]["fields"]),
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/study_track.py"


rule study_tables:
    input:
        code=code_of("study_tables.py"),
        rows=[R(f"study/rows/{stem}.csv") for stem in STUDY_VIS],
    output:
        window=report(R("study/window.csv"), caption="../report/study_window.rst", category="Study"),
        optimum=report(R("study/optimum.csv"), caption="../report/study_optimum.rst", category="Study"),
        markdown=R("study/optimum.md"),
        answer=report(R("study/answer.csv"), caption="../report/study_answer.rst", category="Study"),
        answer_markdown=R("study/answer.md"),
    params:
        plan=STUDY_PLAN.to_dict("records"),
    log:
        R("logs/study/tables.log"),
    benchmark:
        R("benchmarks/study/tables.tsv")
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/study_tables.py"


for _name in STUDY_FIGURES:

    rule:
        name:
            _name
        input:
            code=code_of("figure.py"),
            **figure_inputs(FIGURE[_name]),
        output:
            pdf=R(f"figures/{_name}.pdf"),
            png=report(
                R(f"figures/{_name}.png"),
                caption=f"../../{RESULTS}/report/captions/{_name}.rst",
                category=FIGURE[_name].category,
            ),
        params:
            figure=_name,
            cutoffs=config["tables"]["cutoffs"],
            sep=config["arrays"][config["study"]["array"]]["sep"],
            input_kinds=list(FIGURE[_name].inputs),
        log:
            R(f"logs/figures/{_name}.log"),
        benchmark:
            R(f"benchmarks/figures/{_name}.tsv")
        resources:
            mem_mb=1000,
            runtime=5,
        conda:
            "../envs/nonred.yaml"
        script:
            "../scripts/figure.py"


rule study_captions:
    input:
        code=code_of("study_captions.py"),
        optimum=R("study/optimum.csv"),
        window=R("study/window.csv"),
        answer=R("study/answer.csv"),
    output:
        [R(f"report/captions/{name}.rst") for name in STUDY_FIGURES],
    log:
        R("logs/report/study_captions.log"),
    benchmark:
        R("benchmarks/report/study_captions.tsv")
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/study_captions.py"


rule study:
    input:
        rules.study_tables.output,
        [R(f"figures/{name}.{ext}") for name in STUDY_FIGURES for ext in ("pdf", "png")],
        rules.study_captions.output,
