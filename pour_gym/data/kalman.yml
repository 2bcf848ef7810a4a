# Fitted by `pour-gym fit-kalman` (pour_gym/kalman_fit.py) from simulated pours:
# {opaque: [[milk, 330.0, 97.0, 2.0, 13], [milk, 430.0, 92.0, 2.5, 14]], transparent: [ [water, 330.0, 97.0, 2.0, 11], [water, 430.0, 92.0, 2.5, 12]]}
# command: pour-gym fit-kalman
transparent:
  r_mm2: 0.8421
  q_mm2_per_s3: 25.119
  frames: 111
  bias_mm: -0.6296781006524866
opaque:
  r_mm2: 0.06978
  q_mm2_per_s3: 25.119
  frames: 115
  bias_mm: -0.11106984855866263
