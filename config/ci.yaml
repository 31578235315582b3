# Reduced overlay for CI and quick checks: a small split core and few channels.
arrays:
  hera:   {hex_num: 4, sep: 14.6, split: true}
  half:   {hex_num: 4, sep: 7.3,  split: true}
  double: {hex_num: 4, sep: 29.2, split: true}
frequency:
  n_chan: 16
calibration:
  cutoffs: [3, 6]
tables:
  cutoffs: [3, 6]
