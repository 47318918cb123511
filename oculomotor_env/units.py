"""Unit constants. SI inside the physics; degrees, deg/s, mm and grams-force at the surface."""

import math

GF = 9.80665e-3
"""One gram-force in newtons (the 'g' of the oculomotor literature)."""

DEG = math.pi / 180.0
"""One degree in radians."""

MM = 1e-3
"""One millimetre in metres."""
