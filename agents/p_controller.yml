gains:
  kh: 0.6
  kv: 0.02
  max_rate_mm_s: 15.0
  search_speed: 0.15
  stop_margin_mm: 1.0
  lead_s: 0.3
score_mm: 0.9323
command: pour-gym tune
grid:
  kh:
  - 0.3
  - 0.6
  kv:
  - 0.02
  - 0.05
  max_rate_mm_s:
  - 15.0
  search_speed:
  - 0.15
  stop_margin_mm:
  - 1.0
  lead_s:
  - 0.3
  - 0.6
conditions:
- experiment: tune
  condition: w
  liquid: water
  bottle: small_opening
  cup: blue
  initial_volume_ml: 375.0
  target_height_mm: 45.0
  initial_cup_height_mm: 0.0
  seed: 101
- experiment: tune
  condition: m
  liquid: milk
  bottle: small_opening
  cup: blue
  initial_volume_ml: 325.0
  target_height_mm: 35.0
  initial_cup_height_mm: 0.0
  seed: 102
- experiment: tune
  condition: mt
  liquid: milk
  bottle: small_opening
  cup: text
  initial_volume_ml: 275.0
  target_height_mm: 55.0
  initial_cup_height_mm: 0.0
  seed: 103
