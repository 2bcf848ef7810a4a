# Fitted by `pour-gym fit-flow` (pour_gym/commands/fit_flow.py) against the particle
# liquid on
# [['water', 'small_opening', 300.0, 100.0, 1.5], ['water', 'small_opening', 450.0, 88.0, 2.0], ['water', 'wide_opening', 250.0, 97.0, 1.0], ['olive_oil', 'small_opening', 300.0, 100.0, 2.0], ['olive_oil', 'wide_opening', 350.0, 92.0, 1.5]]
# command: pour-gym fit-flow --out runs/fit_flow/flow.yml --recordings runs/fit_flow/recordings3.npz
discharge: 0.37648
viscous_drag: 0.004977
lag_s: 0.0003
cup_rms_ml:
  water/small_opening/300: 9.02
  water/small_opening/450: 7.696
  water/wide_opening/250: 6.038
  olive_oil/small_opening/300: 9.407
  olive_oil/wide_opening/350: 10.976
crater:
  gain: 19.2301
  frequency_hz: 5.0288
  damping: 0.3575
  width: 0.033911
surface_rms_mm:
  water/small_opening/300: 0.961
  water/small_opening/450: 0.789
  water/wide_opening/250: 1.168
  olive_oil/small_opening/300: 0.834
  olive_oil/wide_opening/350: 0.748
flat_surface_rms_mm:
  water/small_opening/300: 0.968
  water/small_opening/450: 0.803
  water/wide_opening/250: 1.143
  olive_oil/small_opening/300: 0.88
  olive_oil/wide_opening/350: 0.781
