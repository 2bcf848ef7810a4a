# Placeholder until `pour-gym fit-kalman` writes fitted values.
transparent: {r_mm2: 1.0, q_mm2_per_s3: 100.0}
opaque: {r_mm2: 0.1, q_mm2_per_s3: 100.0}
