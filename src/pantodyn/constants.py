"""Physical constants used throughout pantodyn (SI units)."""

#: [m/s^2] standard acceleration of gravity, acting in -z.
GRAVITY = 9.81

#: [m/s] per [km/h]; the one place speeds given in km/h are converted.
KMH = 1.0 / 3.6
