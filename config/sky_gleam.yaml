# Overlay: use the real GLEAM bright-source list instead of the synthetic sky.
# Put the table at resources/gleam_bright.csv first (see README).
sky:
  source: file
  path: resources/gleam_bright.csv
