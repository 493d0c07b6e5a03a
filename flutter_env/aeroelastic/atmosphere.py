"""Sea-level standard atmosphere (ISA): the defaults of a sweep that fixes one of airspeed
and density and of a wing that names no gas of its own."""

SEA_LEVEL_SPEED_OF_SOUND = 340.0  # m/s (ISA 340.29, rounded as the wings use it)
SEA_LEVEL_DENSITY = 1.225  # kg/m^3
