# Example sweep overlay: which cutoff is best? Fiducial errors, finer cutoffs,
# three seeds. Run with
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_cutoffs.yaml
# (add config/sky_synthetic.yaml for the synthetic sky). Every seed also reruns the
# scenarios the figures need; the figures themselves use figure_seed.
seeds: [1, 2, 3]
sweeps:
  - {arrays: [hera], beams: [airy], errors: [fiducial], cuts: [cut2.5, cut3, cut4, cut5, cut6, cut7.5, cut9, nocut]}
