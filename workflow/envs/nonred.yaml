# Conda environment equivalent to `pip install -e .` (used only with --sdm conda).
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - -e ../..
