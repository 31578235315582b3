"""Glue between Snakemake and the package: rule scripts' set-up, the per-scenario steps, code inputs."""
