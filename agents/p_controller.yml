gains:
  kp: 0.015
  slow_band_mm: 16.0
  search_speed: 0.15
  stop_margin_mm: 3.0
score_mm: 1.96665
command: python -m agents.tune
grid:
  kp:
  - 0.015
  - 0.03
  slow_band_mm:
  - 16.0
  - 24.0
  - 32.0
  search_speed:
  - 0.15
  stop_margin_mm:
  - 3.0
  - 6.0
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
