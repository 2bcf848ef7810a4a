"""The height observation: the RGB-D camera model with refraction, the paper's perception
pipeline and Eq. 1, the Kalman filter, and the per-step sensing that joins them."""
