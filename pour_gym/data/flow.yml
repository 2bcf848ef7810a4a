# Fitted by `pour-gym fit-flow` (pour_gym/flow_fit.py) against the particle liquid on
# [['water', 'small_opening', 300.0, 100.0, 1.5], ['water', 'small_opening', 450.0, 88.0, 2.0], ['water', 'wide_opening', 250.0, 97.0, 1.0], ['olive_oil', 'small_opening', 300.0, 100.0, 2.0], ['olive_oil', 'wide_opening', 350.0, 92.0, 1.5]]
# command: pour-gym fit-flow
discharge: 0.35766
viscous_drag: 0.004942
lag_s: 0.00022
cup_rms_ml:
  water/small_opening/300: 8.056
  water/small_opening/450: 3.172
  water/wide_opening/250: 7.85
  olive_oil/small_opening/300: 8.635
  olive_oil/wide_opening/350: 10.047
