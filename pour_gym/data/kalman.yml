# Fitted by `pour-gym fit-kalman` (pour_gym/commands/fit_kalman.py) from simulated
# pours:
# {opaque: [[milk, 330.0, 97.0, 2.0, 13], [milk, 430.0, 92.0, 2.5, 14]], transparent: [[water, 330.0, 97.0, 2.0, 11], [water, 430.0, 92.0, 2.5, 12]]}
# command: pour-gym fit-kalman --out runs/fits/kalman.yml
transparent:
  r_mm2: 2.55343
  q_mm2_per_s3: 4.217
  frames: 111
  bias_mm: -1.2787078232964209
  measurement_rms_mm: 1.5979443185962987
  filtered_rms_mm: 1.2772193105896898
opaque:
  r_mm2: 2.16747
  q_mm2_per_s3: 1000.0
  frames: 120
  bias_mm: 0.4908846700284286
  measurement_rms_mm: 1.4722313979143726
  filtered_rms_mm: 1.4466902581218943
