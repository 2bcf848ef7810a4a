env_id: Pour-v1
pour_gym_version: 0.6.0
grid:
  seed: 90210
  pours_per_condition: 4
  defaults:
    bottle: small_opening
    cup: blue
    initial_volume_ml:
    - 225
    - 275
    - 325
    - 375
    - 425
    - 475
    target_height_mm:
    - 25
    - 35
    - 45
    - 55
    - 65
    initial_cup_height_mm: 0
  experiments:
    liquids:
      vary: liquid
      conditions:
      - water
      - carbonated_water
      - olive_oil
      - milk
      - orange_juice
    initial_volume:
      liquids:
      - water
      - milk
      vary: initial_volume_ml
      conditions:
      - 325
      - 375
      - 425
      - 475
      fixed:
        target_height_mm: 35
    target_height:
      liquids:
      - water
      - milk
      vary: target_height_mm
      conditions:
      - 25
      - 35
      - 45
      - 55
      fixed:
        initial_volume_ml: 425
    bottle_opening:
      paired_with: liquids
      liquids:
      - water
      - milk
      vary: bottle
      conditions:
      - wide_opening
    cups:
      paired_with: liquids
      liquids:
      - water
      - milk
      vary: cup
      conditions:
      - text
      - patterned
    prefilled:
      paired_with: liquids
      liquids:
      - water
      - milk
      vary: initial_cup_height_mm
      conditions:
      - uniform:
        - 12
        - 28
      label: 12-28 mm
args:
  agent: ppo:runs/benchmark_state/ppo/seed_2/model.zip
  experiment: all
  pours: null
  workers: 1
  out: runs/benchmark_state/ppo/seed_2/test_flow
  liquid_model: flow
  resume: false
  backend: local
  randomize: null
  state_rung: true
  grid_seeds: 1
  cup_depths: {}
observation_rung: state
agent_sha1: 91001fccb2e470263c5cd216cce85c02465fbfa0
wall_s: 63.8
