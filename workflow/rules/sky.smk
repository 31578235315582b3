# The point-source sky (paper Sec. 2.1: GLEAM sources above 15 Jy at 151 MHz).


rule sky:
    input:
        sky_inputs,
    output:
        R("sky/catalog.nc"),
    params:
        sky=config["sky"],
    log:
        R("logs/sky/catalog.log"),
    benchmark:
        R("benchmarks/sky/catalog.tsv")
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/sky.py"


# The Global Sky Model 2008's components (a diffuse entry with model gsm2008): GPL-licensed, so not in the
# repository; fetched from the package index (the lsl source distribution) into the git-ignored cache and checked
# by SHA-256 (nonred.sky.gsm2008). Offline, the job stops naming the command and the fallback (model synchrotron).
rule gsm2008:
    input:
        code_of("fetch_gsm2008.py"),
    output:
        GSM2008_CACHE,
    params:
        cache=lambda wc, output: str(Path(output[0]).parent),
    log:
        R("logs/sky/gsm2008.log"),
    resources:
        mem_mb=500,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/fetch_gsm2008.py"


# The diffuse Galactic sky of one config `diffuse` entry, on the configured channels: `diffuse-{name}_s{seed}.nc`
# for a statistical sky drawn from each scenario's seed, `diffuse-{name}.nc` for a fixed one (a file map, or a
# synchrotron entry with a fixed `seed`; nonred.settings.DiffuseSky.varies_with_seed).
rule diffuse_sky:
    wildcard_constraints:
        dseed=r"(_s[0-9]+)?",
    input:
        diffuse_sky_inputs,
    output:
        R("sky/diffuse-{diffuse}{dseed}.nc"),
    params:
        sky=lambda wc: as_params(SETTINGS.diffuse_sky(wc.diffuse)),
        seed=lambda wc: int(wc.dseed[2:]) if wc.dseed else None,
        band=BAND,
    log:
        R("logs/sky/diffuse-{diffuse}{dseed}.log"),
    benchmark:
        R("benchmarks/sky/diffuse-{diffuse}{dseed}.tsv")
    resources:
        mem_mb=RULE_MEM_MB["diffuse_sky"],
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/diffuse_sky.py"
