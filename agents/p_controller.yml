# Placeholder until `python -m agents.tune` writes tuned gains.
gains: {kp: 0.02, search_speed: 0.4, stop_margin_mm: 0.0}
