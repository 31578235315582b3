# Local profile: `snakemake --profile workflow/profiles/default [target]`
# runs on this machine like `make all` (two cores; each job is
# single-threaded) and keeps the jobs that run side by side within the
# memory of a small workstation. Memory per job: see the rule resources
# and the measured numbers in workflow/profiles/slurm/config.yaml.
cores: 2
resources:
  - mem_mb=8000
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
