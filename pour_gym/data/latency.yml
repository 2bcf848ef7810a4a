# Written by `pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out runs/latency.yml`
# (then copied here): the paper's controller tuned at each sensing latency (actuation 0.1 s) on the
# tuning pours, its mean signed error there, and the standard error of the opaque mean. `chosen` is
# the smallest latency whose opaque over-pour is within one standard error of the paper's +2 mm:
# 0.2 s, the env's default (SENSING_LATENCY_S; see docs/fidelity.md).
chosen: &id001
  sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 2.782
  opaque_signed_mm: 1.65
  opaque_signed_se_mm: 0.374
  transparent_signed_mm: 3.915
  mean_pour_s: 28.77
candidates:
- sensing_latency_s: 0.0
  actuation_latency_s: 0.1
  gains:
    kp: 0.0005
    search_speed: 0.08
  score_mm: 1.898
  opaque_signed_mm: 1.28
  opaque_signed_se_mm: 0.344
  transparent_signed_mm: 2.517
  mean_pour_s: 27.2
- sensing_latency_s: 0.1
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 2.244
  opaque_signed_mm: 1.242
  opaque_signed_se_mm: 0.165
  transparent_signed_mm: 3.245
  mean_pour_s: 29.47
- *id001
- sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 3.418
  opaque_signed_mm: 1.596
  opaque_signed_se_mm: 0.35
  transparent_signed_mm: 5.241
  mean_pour_s: 28.14
- sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 4.273
  opaque_signed_mm: 2.258
  opaque_signed_se_mm: 0.385
  transparent_signed_mm: 6.289
  mean_pour_s: 27.54
- sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 4.893
  opaque_signed_mm: 2.778
  opaque_signed_se_mm: 0.599
  transparent_signed_mm: 7.009
  mean_pour_s: 26.98
- sensing_latency_s: 0.6
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 5.772
  opaque_signed_mm: 3.302
  opaque_signed_se_mm: 0.793
  transparent_signed_mm: 8.242
  mean_pour_s: 26.64
- sensing_latency_s: 0.8
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 8.377
  opaque_signed_mm: 5.048
  opaque_signed_se_mm: 1.152
  transparent_signed_mm: 11.706
  mean_pour_s: 26.12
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
