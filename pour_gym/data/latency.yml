# Written by `pour-gym tune --calibrate-latency --workers 2 --out runs/latency2.yml` (flow liquid):
# the paper's controller tuned at each sensing latency (actuation 0.1 s) on the tuning pours,
# and its mean signed error there. No latency in 0-0.5 s gives the paper's +2 mm for opaque
# liquids (+0.1 to +0.3 mm at all of them), so `chosen` (the closest) is not made the env's
# default: the default stays 0.2 s sensing + 0.1 s actuation (see README, Fidelity).
chosen: &id001
  sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 2.915
  opaque_signed_mm: 0.329
  transparent_signed_mm: 5.502
candidates:
- sensing_latency_s: 0.0
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 0.225
  opaque_signed_mm: 0.11
  transparent_signed_mm: 0.135
- sensing_latency_s: 0.1
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 0.43
  opaque_signed_mm: 0.096
  transparent_signed_mm: 0.734
- sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 0.913
  opaque_signed_mm: 0.103
  transparent_signed_mm: 1.37
- sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 1.528
  opaque_signed_mm: 0.103
  transparent_signed_mm: 2.953
- sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 2.115
  opaque_signed_mm: 0.284
  transparent_signed_mm: 3.923
- *id001
target_opaque_signed_mm: 2.0
conditions:
- - water
  - small_opening
  - blue
  - 375.0
  - 45.0
- - milk
  - small_opening
  - text
  - 275.0
  - 55.0
- - olive_oil
  - wide_opening
  - patterned
  - 425.0
  - 35.0
- - orange_juice
  - small_opening
  - patterned
  - 325.0
  - 25.0
- - carbonated_water
  - wide_opening
  - text
  - 475.0
  - 65.0
- - milk
  - wide_opening
  - blue
  - 425.0
  - 35.0
- - water
  - small_opening
  - patterned
  - 375.0
  - 45.0
- - milk
  - small_opening
  - blue
  - 325.0
  - 35.0
- - water
  - wide_opening
  - text
  - 225.0
  - 25.0
- - orange_juice
  - wide_opening
  - blue
  - 475.0
  - 55.0
command: pour-gym tune --calibrate-latency --liquid-model flow
