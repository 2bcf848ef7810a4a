# Fitted by `pour-gym fit-kalman` (pour_gym/commands/fit_kalman.py) from simulated
# pours:
# {opaque: [[milk, 330.0, 97.0, 2.0, 13], [milk, 430.0, 92.0, 2.5, 14]], transparent: [[water, 330.0, 97.0, 2.0, 11], [water, 430.0, 92.0, 2.5, 12]]}
# command: pour-gym fit-kalman --out runs/kalman_refit.yml
transparent:
  r_mm2: 0.92768
  q_mm2_per_s3: 3.162
  frames: 113
  bias_mm: -0.659919984800633
  measurement_rms_mm: 0.9631613628255645
  filtered_rms_mm: 0.6704228758347458
opaque:
  r_mm2: 0.07362
  q_mm2_per_s3: 5.623
  frames: 117
  bias_mm: -0.19107825085713429
  measurement_rms_mm: 0.27133369109070177
  filtered_rms_mm: 0.2280170032045103
