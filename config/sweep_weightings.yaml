# Example overlay, the weighting axis: binary cutoffs against Gaussian weightings
# w_b = exp(-|b|^2 / (2 (X sep)^2)) (Ewall-Wice et al. 2017), fiducial errors.
#   .venv/bin/snakemake -c2 --configfile config/config.yaml config/sweep_weightings.yaml
sweeps:
  - {arrays: [hera], beams: [airy], errors: [fiducial], cuts: [cut4, cut5, gauss2, gauss3, gauss5, gauss8]}
