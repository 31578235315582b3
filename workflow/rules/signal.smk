# The 21 cm signal: 21cmFAST Delta^2(k) at z = 8.5 (paper Fig. 5).


rule eor_signal:
    input:
        signal_inputs,
    output:
        R("signal/eor21.nc"),
    params:
        signal=config["signal"],
    log:
        R("logs/signal/eor21.log"),
    benchmark:
        R("benchmarks/signal/eor21.tsv")
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/eor_signal.py"
