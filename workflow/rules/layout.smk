# Nominal array layouts and their redundant groups (paper Fig. 1, Table 2).


rule layout:
    input:
        code=code_of("layout.py"),
        script="workflow/scripts/layout.py",
    output:
        R("layout/{array}.nc"),
    params:
        spec=lambda wc: config["arrays"][wc.array],
    log:
        R("logs/layout/{array}.log"),
    benchmark:
        R("benchmarks/layout/{array}.tsv")
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/layout.py"
