# The paper's six experiments (Do & Burgard, Sec. 4), 10 pours per condition, 290 pours.
# Values left as lists are drawn per pour (from a fixed seed) under the paper's rule:
# initial volume >= volume the target needs + 100 ml (and target >= pre-fill + 10 mm).
seed: 2024
pours_per_condition: 10
defaults:
  bottle: small_opening
  cup: blue
  initial_volume_ml: [200, 250, 300, 350, 400, 450, 500]
  target_height_mm: [20, 30, 40, 50, 60, 70]
  initial_cup_height_mm: 0
experiments:
  liquids:
    vary: liquid
    conditions: [water, carbonated_water, olive_oil, milk, orange_juice]
  initial_volume:
    liquids: [water, milk]
    vary: initial_volume_ml
    conditions: [350, 400, 450, 500]
    fixed: {target_height_mm: 40}
  target_height:
    liquids: [water, milk]
    vary: target_height_mm
    conditions: [30, 40, 50, 60]
    fixed: {initial_volume_ml: 400}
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
    conditions: [{uniform: [10, 30]}]
    label: "10-30 mm"
