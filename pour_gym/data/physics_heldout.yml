# The held-out physics set: `pour-gym evaluate --randomize heldout`.
# Every range is wider than randomize=True's default (pour_gym/randomize.py, PARAMS), about
# 1.5-2x its spread around the nominal value, so a policy trained with randomize=True meets
# physics it never trained on. Parameters a liquid model lacks are left out for it.
discharge_scale: [0.85, 1.15]
viscosity_scale: [0.7, 1.45]
wall_shear_scale: [0.7, 1.45]
bottle_volume_scale: [0.95, 1.05]
sensing_latency_s: [0.3, 0.9]
actuation_latency_s: [0.0, 0.3]
latency_jitter: [0.0, 0.3]
max_accel: [2.0, 10.0]
camera_pitch_deg: [-3.0, 3.0]
camera_yaw_deg: [-3.0, 3.0]
camera_x_mm: [-8.0, 8.0]
camera_y_mm: [-8.0, 8.0]
camera_z_mm: [-8.0, 8.0]
depth_bias_mm: [-5.0, 5.0]
depth_scale: [0.985, 1.015]
noise_scale: [0.7, 2.0]
frame_dropout: [0.0, 0.15]
cup_depth_scale: [0.85, 1.15]
cup_flare_scale: [0.25, 1.75]
