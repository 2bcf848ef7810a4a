# Written by `pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out runs/tune/latency.yml`
# (then copied here): the paper's controller tuned at each sensing latency (actuation 0.1 s) on the
# tuning pours, its mean signed error there, and the standard error of the opaque mean. `chosen` is
# the smallest latency whose opaque over-pour is within one standard error of the paper's +2 mm:
# 0.3 s, the env's default (SENSING_LATENCY_S; see docs/fidelity.md).
chosen: &id001
  sensing_latency_s: 0.3
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 3.839
  opaque_signed_mm: 2.312
  opaque_signed_se_mm: 1.007
  transparent_signed_mm: 5.366
  mean_pour_s: 28.92
candidates:
- sensing_latency_s: 0.0
  actuation_latency_s: 0.1
  gains:
    kp: 0.0005
    search_speed: 0.08
  score_mm: 1.777
  opaque_signed_mm: 1.226
  opaque_signed_se_mm: 0.279
  transparent_signed_mm: 2.328
  mean_pour_s: 28.14
- sensing_latency_s: 0.1
  actuation_latency_s: 0.1
  gains:
    kp: 0.0005
    search_speed: 0.08
  score_mm: 2.41
  opaque_signed_mm: 1.4
  opaque_signed_se_mm: 0.37
  transparent_signed_mm: 3.42
  mean_pour_s: 27.69
- sensing_latency_s: 0.2
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 2.778
  opaque_signed_mm: 1.401
  opaque_signed_se_mm: 0.272
  transparent_signed_mm: 4.154
  mean_pour_s: 29.65
- *id001
- sensing_latency_s: 0.4
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 4.502
  opaque_signed_mm: 2.748
  opaque_signed_se_mm: 1.104
  transparent_signed_mm: 6.256
  mean_pour_s: 28.35
- sensing_latency_s: 0.5
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 5.162
  opaque_signed_mm: 3.21
  opaque_signed_se_mm: 1.153
  transparent_signed_mm: 7.113
  mean_pour_s: 27.97
- sensing_latency_s: 0.6
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 5.843
  opaque_signed_mm: 3.453
  opaque_signed_se_mm: 1.124
  transparent_signed_mm: 8.233
  mean_pour_s: 27.44
- sensing_latency_s: 0.8
  actuation_latency_s: 0.1
  gains:
    kp: 0.0002
    search_speed: 0.08
  score_mm: 7.956
  opaque_signed_mm: 4.655
  opaque_signed_se_mm: 1.343
  transparent_signed_mm: 11.256
  mean_pour_s: 26.9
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
