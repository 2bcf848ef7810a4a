env_id: Pour-v1
pour_gym_version: 0.6.0
grid:
  seed: 2024
  pours_per_condition: 10
  defaults:
    bottle: small_opening
    cup: blue
    initial_volume_ml:
    - 200
    - 250
    - 300
    - 350
    - 400
    - 450
    - 500
    target_height_mm:
    - 20
    - 30
    - 40
    - 50
    - 60
    - 70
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
      - 350
      - 400
      - 450
      - 500
      fixed:
        target_height_mm: 40
    target_height:
      liquids:
      - water
      - milk
      vary: target_height_mm
      conditions:
      - 30
      - 40
      - 50
      - 60
      fixed:
        initial_volume_ml: 400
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
        - 10
        - 30
      label: 10-30 mm
args:
  agent: dagger
  experiment: all
  pours: null
  workers: 2
  out: runs/v1/ev/flow_dagger
  liquid_model: flow
  resume: false
  backend: local
  randomize: null
  state_rung: false
  grid_seeds: 1
  cup_depths: {}
observation_rung: camera
agent_sha1: 6697ac164ff0f199aa56d4331d86bd5a0200a600
wall_s: 84.0
