# The shipped test grid: the paper's six experiments (Do & Burgard, Sec. 4) at values off the
# paper's own, with a seed of its own, 4 pours per condition (116 pours). No training, tuning or
# selection code reads it (tests/test_evaluate.py checks that): it is the set a policy whose
# recipe or checkpoint the paper's grid chose is reported on
# (`pour-gym evaluate --grid test`). Values left as lists are drawn per pour under the paper's
# rule (initial volume >= the volume the target needs + 100 ml; target >= pre-fill + 10 mm).
seed: 90210
pours_per_condition: 4
defaults:
  bottle: small_opening
  cup: blue
  initial_volume_ml: [225, 275, 325, 375, 425, 475]
  target_height_mm: [25, 35, 45, 55, 65]
  initial_cup_height_mm: 0
experiments:
  liquids:
    vary: liquid
    conditions: [water, carbonated_water, olive_oil, milk, orange_juice]
  initial_volume:
    liquids: [water, milk]
    vary: initial_volume_ml
    conditions: [325, 375, 425, 475]
    fixed: {target_height_mm: 35}
  target_height:
    liquids: [water, milk]
    vary: target_height_mm
    conditions: [25, 35, 45, 55]
    fixed: {initial_volume_ml: 425}
  bottle_opening:
    paired_with: liquids  # the same volumes, targets and seeds as its pours
    liquids: [water, milk]
    vary: bottle
    conditions: [wide_opening]
  cups:
    paired_with: liquids  # the same volumes, targets and seeds as its pours
    liquids: [water, milk]
    vary: cup
    conditions: [text, patterned]
  prefilled:
    paired_with: liquids  # the same volumes, targets and seeds as its pours
    liquids: [water, milk]
    vary: initial_cup_height_mm
    conditions: [{uniform: [12, 28]}]
    label: "12-28 mm"
