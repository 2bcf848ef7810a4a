# Tuned gains of the baselines (pour_gym/commands/tune.py), at the env's default loop delays.
paper:
  gains:
    kp: 0.0002
    search_speed: 0.08
    flow_rate_mm_s: 1.0
    hold_timeout_s: 2.0
  score_mm: 3.839
  opaque_signed_mm: 2.312
  transparent_signed_mm: 5.366
  mean_pour_s: 28.92
  command: pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out
    runs/tune/latency.yml (the gains tuned at the chosen 0.3 s sensing + 0.1 s actuation)
rate:
  gains:
    kh: 0.6
    kv: 0.005
    search_speed: 0.08
  score_mm: 2.0209
  mean_signed_mm: 2.0209
  mean_pour_s: 26.76
  max_mean_pour_s: 30.0
  command: pour-gym tune --agent p-controller-rate --liquid-model flow
  grid:
    kh:
    - 0.1
    - 0.2
    - 0.3
    - 0.6
    kv:
    - 0.005
    - 0.01
    - 0.02
    search_speed:
    - 0.08
    - 0.15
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
lead:
  gains:
    kh: 0.6
    kv: 0.01
    lead_s: 0.3
    search_speed: 0.08
  score_mm: 4.7969
  mean_signed_mm: -2.4482
  mean_pour_s: 24.55
  max_mean_pour_s: 30.0
  command: pour-gym tune --agent p-controller-lead --liquid-model flow
  grid:
    kh:
    - 0.15
    - 0.3
    - 0.6
    kv:
    - 0.01
    - 0.02
    lead_s:
    - 0.3
    - 0.6
    - 0.9
    search_speed:
    - 0.08
    - 0.15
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
