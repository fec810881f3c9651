"""Units: configs and outputs are in mm, deg, N, N/mm, N*mm/deg (SPEC section 1); the model
and the solver work in SI (m, rad, N, N/m, N*m/rad). The one place for the factors."""

import math

MM = 1e-3  # mm -> m
DEG = math.pi / 180.0  # deg -> rad
RAD2DEG = 180.0 / math.pi  # rad -> deg
RATE_T = 1e3  # N/mm -> N/m
RATE_R = 1e-3 / DEG  # N*mm/deg -> N*m/rad
