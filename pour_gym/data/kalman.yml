# Fitted by `pour-gym fit-kalman` (pour_gym/kalman_fit.py) from simulated pours:
# {opaque: [[milk, 330.0, 97.0, 2.0, 13], [milk, 430.0, 92.0, 2.5, 14]], transparent: [[water, 330.0, 97.0, 2.0, 11], [water, 430.0, 92.0, 2.5, 12]]}
# command: pour-gym fit-kalman
transparent:
  r_mm2: 0.85849
  q_mm2_per_s3: 4.217
  frames: 110
  bias_mm: -0.6226765127951474
  measurement_rms_mm: 0.9265448926143601
  filtered_rms_mm: 0.6509188085765429
opaque:
  r_mm2: 0.10002
  q_mm2_per_s3: 13.335
  frames: 115
  bias_mm: -0.05519876086631646
  measurement_rms_mm: 0.3162633890665196
  filtered_rms_mm: 0.27573356861867726
