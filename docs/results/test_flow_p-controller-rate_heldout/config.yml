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
  agent: p-controller-rate
  experiment: all
  pours: null
  workers: 2
  out: runs/v1/ev/test_flow_p-controller-rate_heldout
  liquid_model: flow
  resume: false
  backend: local
  randomize: heldout
  state_rung: false
  grid_seeds: 1
  cup_depths: {}
observation_rung: camera
agent_sha1: 23b1478e2062a569f2bdbbefb9b4f1025647a61f
randomize:
  discharge_scale:
  - 0.85
  - 1.15
  viscosity_scale:
  - 0.7
  - 1.45
  bottle_volume_scale:
  - 0.95
  - 1.05
  sensing_latency_s:
  - 0.3
  - 0.9
  actuation_latency_s:
  - 0.0
  - 0.3
  latency_jitter:
  - 0.0
  - 0.3
  max_accel:
  - 2.0
  - 10.0
  camera_pitch_deg:
  - -3.0
  - 3.0
  camera_yaw_deg:
  - -3.0
  - 3.0
  camera_x_mm:
  - -8.0
  - 8.0
  camera_y_mm:
  - -8.0
  - 8.0
  camera_z_mm:
  - -8.0
  - 8.0
  depth_bias_mm:
  - -5.0
  - 5.0
  depth_scale:
  - 0.985
  - 1.015
  noise_scale:
  - 0.7
  - 2.0
  frame_dropout:
  - 0.0
  - 0.15
  cup_depth_scale:
  - 0.85
  - 1.15
  cup_flare_scale:
  - 0.25
  - 1.75
wall_s: 50.1
