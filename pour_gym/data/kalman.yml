# Fitted by `pour-gym fit-kalman` (pour_gym/commands/fit_kalman.py) from simulated
# pours:
# {opaque: [[milk, 330.0, 97.0, 2.0, 13], [milk, 430.0, 92.0, 2.5, 14]], transparent: [[water, 330.0, 97.0, 2.0, 11], [water, 430.0, 92.0, 2.5, 12]]}
# command: pour-gym fit-kalman --out runs/fits/kalman.yml
transparent:
  r_mm2: 2.17913
  q_mm2_per_s3: 4.217
  frames: 112
  bias_mm: -1.1852958747690479
  measurement_rms_mm: 1.4761879927579316
  filtered_rms_mm: 1.1837859645087006
opaque:
  r_mm2: 47.40215
  q_mm2_per_s3: 10000.0
  frames: 120
  bias_mm: 3.992618043999168
  measurement_rms_mm: 6.884921582122227
  filtered_rms_mm: 6.787482812657091
