# Snakemake profile for a SLURM cluster (snakemake-executor-plugin-slurm,
# installed by `make install`). Use from the repository root:
#   snakemake --profile workflow/profiles/slurm            # the paper (`all`)
#   snakemake --profile workflow/profiles/slurm export     # uvh5/calfits exports
#   snakemake --profile workflow/profiles/slurm study      # the weighting study (127 jobs; no vis files)
# Account and partition: uncomment `slurm_account` / `slurm_partition` below
# (or copy this folder and edit the copy); README "On a cluster".
executor: slurm
jobs: 100                     # at most this many SLURM jobs queued or running
latency-wait: 60              # s to wait for outputs to appear on a shared file system
retries: 1                    # resubmit a failed job once (node failures)
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true

# Resource numbers: the measured results/benchmarks/<rule>/*.tsv of this
# machine (max_rss in MB, wall s), for the full paper configuration
# (HERA core, 320 antennas, 51,040 baselines, 100 channels; scenario
# hera_airy_fiducial_s1, nocut and cut6, and the 9 error-grid
# simulations behind fig02) and for config/ci.yaml, with margins: memory
# about 2.5-3x the largest max_rss, rounded up; runtime at least 5 min and
# 5-10x the largest wall time (wall times were taken with the two cores
# shared by other work, ~4x the CPU time). Measured (full size):
#   layout      3.2 s   118 MB     simulate    <=40 s  485 MB
#   calibrate   101 s   584 MB     pspec       7.4 s   518 MB
#   fig02       34 s   1147 MB     fig01       1.8 s   163 MB
#   table_cutoffs 1.6 s 127 MB     export_vis  19 s    685 MB
#   export_cal  18 s    427 MB
# (measured before lincal was compiled; since then a calibrate job takes
# 3-8 s and ~500 MB, and the numbers below are generous bounds)
# and (CI config; independent of the array size) sky 2.2 s 129 MB,
# table_errors 0.6 s 98 MB, metrics 0.8 s 88 MB, other figures <=10 s 217 MB.
# Rules not listed (eor_signal, paper_numbers, paper) keep the resources
# of their rule definitions (eor_signal may run 21cmFAST: 4 GB, 30 min).
default-resources:
  mem_mb: 1000
  runtime: 10
  # slurm_account: "my_account"
  # slurm_partition: "my_partition"

# Every rule is single-threaded (the Snakefile pins BLAS to one thread).
set-threads:
  layout: 1
  sky: 1
  simulate: 1
  calibrate: 1
  pspec: 1
  export_vis: 1
  export_cal: 1
  study_rows: 1

set-resources:
  layout: {mem_mb: 500, runtime: 5}
  sky: {mem_mb: 500, runtime: 5}
  table_cutoffs: {mem_mb: 500, runtime: 5}
  table_errors: {mem_mb: 500, runtime: 5}
  simulate: {mem_mb: 1500, runtime: 10}
  calibrate: {mem_mb: 2000, runtime: 20}
  pspec: {mem_mb: 1500, runtime: 10}
  metrics: {mem_mb: 500, runtime: 5}
  fig01_layout: {mem_mb: 1000, runtime: 5}
  fig02_redundancy_scatter: {mem_mb: 3000, runtime: 10}
  fig03_gain_errors_arrays: {mem_mb: 3000, runtime: 10}
  fig04_beams: {mem_mb: 1000, runtime: 5}
  fig05_signal: {mem_mb: 1000, runtime: 5}
  fig06_fiducial: {mem_mb: 1000, runtime: 5}
  fig07_error_grid: {mem_mb: 1000, runtime: 5}
  fig08_array_sizes: {mem_mb: 1000, runtime: 5}
  fig09_redundancy: {mem_mb: 1000, runtime: 5}
  fig10_gain_errors_cutoffs: {mem_mb: 3000, runtime: 10}
  fig11_cutoffs: {mem_mb: 1000, runtime: 5}
  fig12_cutoff_comparison: {mem_mb: 1000, runtime: 5}
  export_vis: {mem_mb: 2000, runtime: 10}
  export_cal: {mem_mb: 1000, runtime: 5}
  # study_rows: one scenario simulated in memory, up to 13 weightings (calibrate + pspec + metrics each); a
  # track's snapshots' noise-free data kept between its two passes. Measured in the full study (2026-12-16):
  # snapshots 10-86 s wall, peak 0.64-0.89 GB; 5-snapshot tracks 92-444 s, peak 0.87-1.14 GB. The runtime is
  # the rule's own (30 min for a snapshot, 10 min per snapshot of a track).
  study_rows: {mem_mb: 3000}
  redundancy_metrics: {mem_mb: 3000, runtime: 10}
  gain_metrics: {mem_mb: 3000, runtime: 10}

# Small jobs are batched: one SLURM job per group instead of one per rule
# instance (each submission costs scheduler latency that dwarfs a few
# seconds of work). simulate and calibrate stay one job each.
groups:
  - layout=setup
  - sky=setup
  - table_errors=setup
  - pspec=pspec
  - table_cutoffs=summary
  - metrics=summary
  - fig01_layout=summary
  - fig02_redundancy_scatter=summary
  - fig03_gain_errors_arrays=summary
  - fig04_beams=summary
  - fig05_signal=summary
  - fig06_fiducial=summary
  - fig07_error_grid=summary
  - fig08_array_sizes=summary
  - fig09_redundancy=summary
  - fig10_gain_errors_cutoffs=summary
  - fig11_cutoffs=summary
  - fig12_cutoff_comparison=summary
  - export_cal=export_cal
  - claims=summary
  - captions=summary
  - redundancy_metrics=summary
  - gain_metrics=summary
  - study_tables=summary
  - fig13_weighting_curves=summary
  - fig14_optimum_vs_level=summary
  - fig15_optimum_fields_gains=summary
  - fig16_practice=summary
  - fig17_beams=summary
  - fig18_diffuse=summary
  - fig19_answer=summary
  - study_captions=summary
group-components:
  - setup=10
  - pspec=25
  - summary=25
  - export_cal=25
# A group job runs its members side by side up to this much memory (per
# group job: mem_mb has "local" scope), and in series beyond it; e.g. the
# 19 pspec jobs of the paper become one 4-5 CPU, 7.5 GB, ~40 min job.
resources:
  - mem_mb=8000
