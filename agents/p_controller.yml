# Tuned gains of the baselines (see pour_gym/commands/tune.py), at the env's default loop delays.
paper:
  gains:
    kh: 0.3
    kv: 0.02
    max_rate_mm_s: 15.0
    search_speed: 0.15
    hold_timeout_s: 2.0
  score_mm: 1.126
  opaque_signed_mm: 0.15
  transparent_signed_mm: 2.102
  command: pour-gym tune --calibrate-latency --liquid-model flow --workers 2 --out
    runs/latency.yml (the gains tuned at 0.2 s sensing + 0.1 s actuation)
lead:
  gains:
    kh: 0.3
    kv: 0.02
    max_rate_mm_s: 15.0
    search_speed: 0.15
    stop_margin_mm: 1.0
    lead_s: 0.3
    hold_timeout_s: 2.0
  score_mm: 3.46
  mean_signed_mm: -1.7601
  command: pour-gym tune --agent p-controller-lead --liquid-model flow --workers 2
    --out runs/p_controller_lead.yml
  grid:
    kh:
    - 0.3
    - 0.6
    kv:
    - 0.02
    - 0.05
    lead_s:
    - 0.3
    - 0.6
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
