# The manuscript (not part of the default target): needs latexmk and TeX Live.


rule paper:
    input:
        tex="paper/ms.tex",
        macros=R("paper/numbers.tex"),
        claims=R("paper/claims.tex"),
        study=R("paper/study.tex"),
        study_table=R("paper/study_table.tex"),
        answer_table=R("paper/answer_table.tex"),
        study_figures=[R(f"figures/{name}.pdf") for name in STUDY_FIGURES],
        tables=rules.tables.input,
        figures=rules.figures.input,
    output:
        R("paper/ms.pdf") if RUN else "paper/ms.pdf",
    params:
        # a named run builds a copy of the manuscript whose ../results/ paths point into its own folder
        texdir=lambda wildcards, output: os.path.dirname(output[0]),
    log:
        R("logs/paper/ms.log"),
    benchmark:
        R("benchmarks/paper/ms.tsv")
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/nonred.yaml"
    shell:
        (
            "cd paper && latexmk -pdf -interaction=nonstopmode -halt-on-error ms.tex > ../{log} 2>&1"
            if not RUN
            else "sed 's#[.][.]/results/#../#g' {input.tex} > {params.texdir}/ms.tex && log=$(pwd)/{log} && "
            "cd {params.texdir} && latexmk -pdf -interaction=nonstopmode -halt-on-error ms.tex > $log 2>&1"
        )


rule paper_numbers:
    input:
        code=code_of("paper_numbers.py"),
        window=R("metrics/window.csv"),
        cutoffs=R("tables/cutoffs.csv"),
        catalog=R("sky/catalog.nc"),
        claims=R("claims.csv"),
        vis=_files("vis", [sc for sc in FIGS["fig06"] if sc.errors == "none"]),
        optimum=R("study/optimum.csv"),
        study_window=R("study/window.csv"),
        answer=R("study/answer.csv"),
    output:
        numbers=R("paper/numbers.tex"),
        claims=R("paper/claims.tex"),
        study=R("paper/study.tex"),
        study_table=R("paper/study_table.tex"),
        answer_table=R("paper/answer_table.tex"),
    params:
        seed=config["figure_seed"],
    log:
        R("logs/paper/numbers.log"),
    benchmark:
        R("benchmarks/paper/numbers.tsv")
    resources:
        mem_mb=500,
        runtime=2,
    conda:
        "../envs/nonred.yaml"
    script:
        "../scripts/paper_numbers.py"
