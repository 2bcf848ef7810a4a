# Written by `pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out runs/tune/latency.yml`
# (then copied here): the paper's controller tuned at each sensing latency (actuation 0.1 s) on the
# tuning pours, its mean signed error there, and the standard error of the opaque mean. `chosen` is
# the smallest latency whose opaque over-pour is within one standard error of the paper's +2 mm:
# 0.6 s, the env's default (SENSING_LATENCY_S; see docs/fidelity.md).
chosen: &id001
  sensing_latency_s: 0.6
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 5.257
  opaque_signed_mm: 1.951
  opaque_signed_se_mm: 0.315
  transparent_signed_mm: 8.563
  mean_pour_s: 27.96
candidates:
- sensing_latency_s: 0.0
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 1.479
  opaque_signed_mm: 0.23
  opaque_signed_se_mm: 0.284
  transparent_signed_mm: 2.459
  mean_pour_s: 29.79
- sensing_latency_s: 0.1
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 1.812
  opaque_signed_mm: 0.454
  opaque_signed_se_mm: 0.202
  transparent_signed_mm: 3.143
  mean_pour_s: 29.53
- sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 2.483
  opaque_signed_mm: 0.707
  opaque_signed_se_mm: 0.346
  transparent_signed_mm: 4.235
  mean_pour_s: 29.2
- sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 2.883
  opaque_signed_mm: 0.861
  opaque_signed_se_mm: 0.264
  transparent_signed_mm: 4.906
  mean_pour_s: 28.72
- sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 3.535
  opaque_signed_mm: 1.049
  opaque_signed_se_mm: 0.433
  transparent_signed_mm: 6.02
  mean_pour_s: 28.4
- sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 4.29
  opaque_signed_mm: 1.398
  opaque_signed_se_mm: 0.494
  transparent_signed_mm: 7.181
  mean_pour_s: 28.4
- *id001
- sensing_latency_s: 0.8
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 7.215
  opaque_signed_mm: 2.634
  opaque_signed_se_mm: 0.524
  transparent_signed_mm: 11.796
  mean_pour_s: 27.46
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
