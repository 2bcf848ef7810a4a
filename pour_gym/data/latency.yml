# Written by `pour-gym tune --calibrate-latency --workers 2 --out runs/latency.yml` (flow liquid):
# the sensing latency at which the paper's controller, tuned at it, over-pours opaque liquids
# by about the paper's 2 mm on the tuning conditions. The env's defaults are the chosen ones.
chosen: &id001
  sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 4.942
  opaque_signed_mm: 1.605
  transparent_signed_mm: 6.983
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
  score_mm: 3.993
  opaque_signed_mm: -0.192
  transparent_signed_mm: 5.115
- *id001
- sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 6.191
  opaque_signed_mm: 3.414
  transparent_signed_mm: 8.968
- sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.01
  score_mm: 8.174
  opaque_signed_mm: 4.592
  transparent_signed_mm: 11.756
- sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kh: 0.3
    kv: 0.05
  score_mm: 10.607
  opaque_signed_mm: 6.34
  transparent_signed_mm: 14.875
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
