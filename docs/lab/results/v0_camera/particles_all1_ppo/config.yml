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
      liquids:
      - water
      - milk
      vary: bottle
      conditions:
      - wide_opening
    cups:
      liquids:
      - water
      - milk
      vary: cup
      conditions:
      - text
      - patterned
    prefilled:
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
  agent: ppo
  experiment: all
  pours: 1
  workers: 1
  out: runs/particles_all1_ppo_e2e
  liquid_model: particles
  resume: false
  backend: local
  randomize: null
agent_sha1: d7975e5f1ee18ca0ebc67131645bed5942996ab3
wall_s: 1141.6
