# Conda environment equivalent to `make install` (used only with --sdm conda):
# Python 3.11 and, through pip, exactly the versions of requirements.lock,
# then nonred itself (its dependencies are all in the lock, so pip adds nothing).
channels: [conda-forge]
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.lock
      - -e ../..
