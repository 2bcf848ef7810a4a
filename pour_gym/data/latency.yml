# Written by `pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out runs/latency.yml`
# (then copied here): the paper's controller tuned at each sensing latency (actuation 0.1 s) on the
# tuning pours, and its mean signed error there. No latency in 0-0.5 s gives the paper's +2 mm for
# opaque liquids (+0.14 to +0.24 mm at all of them), so `chosen` (the closest) is not made the env's
# default: the default stays 0.2 s sensing + 0.1 s actuation (see README, Fidelity).
chosen: &id001
  sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 2.225
  opaque_signed_mm: 0.235
  transparent_signed_mm: 4.033
candidates:
- sensing_latency_s: 0.0
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 0.281
  opaque_signed_mm: 0.185
  transparent_signed_mm: 0.271
- sensing_latency_s: 0.1
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 0.598
  opaque_signed_mm: 0.14
  transparent_signed_mm: 0.876
- sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 1.126
  opaque_signed_mm: 0.15
  transparent_signed_mm: 2.102
- sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 1.57
  opaque_signed_mm: 0.135
  transparent_signed_mm: 2.944
- *id001
- sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.02
  score_mm: 2.698
  opaque_signed_mm: 0.165
  transparent_signed_mm: 5.229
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
command: pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out runs/latency.yml
