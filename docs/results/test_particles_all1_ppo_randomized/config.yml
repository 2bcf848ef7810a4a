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
  agent: ppo
  experiment: all
  pours: 1
  workers: 2
  out: runs/v1s/ev/test_particles_all1_ppo_randomized
  liquid_model: particles
  resume: false
  backend: local
  randomize: default
  state_rung: false
  grid_seeds: 1
  cup_depths: {}
observation_rung: camera
agent_sha1: 1d89ddcbf116c970c94da55158223fa9c4b00c29
randomize:
  viscosity_scale:
  - 0.8
  - 1.25
  wall_shear_scale:
  - 0.8
  - 1.25
  bottle_volume_scale:
  - 0.97
  - 1.03
  sensing_latency_s:
  - 0.4
  - 0.8
  actuation_latency_s:
  - 0.0
  - 0.2
  latency_jitter:
  - 0.0
  - 0.2
  max_accel:
  - 3.0
  - 8.0
  camera_pitch_deg:
  - -2.0
  - 2.0
  camera_yaw_deg:
  - -2.0
  - 2.0
  camera_x_mm:
  - -5.0
  - 5.0
  camera_y_mm:
  - -5.0
  - 5.0
  camera_z_mm:
  - -5.0
  - 5.0
  depth_bias_mm:
  - -3.0
  - 3.0
  depth_scale:
  - 0.99
  - 1.01
  noise_scale:
  - 0.8
  - 1.5
  frame_dropout:
  - 0.0
  - 0.1
  cup_depth_scale:
  - 0.9
  - 1.1
  cup_flare_scale:
  - 0.5
  - 1.5
wall_s: 312.3
