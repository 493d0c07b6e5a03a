"""The Goland wing (Goland, J. Appl. Mech. 1945; Goland & Luke, J. Aero. Sci. 1948):
uniform, unswept cantilever, 6.096 m by
1.8288 m, elastic axis at 33 % chord, centre of mass at 43 %, with a trailing-edge
control surface on the outboard 20 % of the span (SHARPy's control-surface variant).
Flutter is sought by an airspeed sweep at sea-level density, incompressible."""

from __future__ import annotations

import dataclasses
import math

from flutter_env.aeroelastic.atmosphere import SEA_LEVEL_DENSITY, SEA_LEVEL_SPEED_OF_SOUND
from flutter_env.wings.beam_wing import BeamWing

GOLAND = BeamWing(
    name="goland",
    description="Goland wing (Goland 1945), uniform cantilever, outboard 20 % span flap",
    semispan=6.096, root_chord=1.8288, tip_chord=1.8288, le_sweep=0.0,
    ea_fraction=0.33, cg_fraction=0.43, EI_root=9.77221e6, GJ_root=0.987581e6, mass_root=35.71,
    gyration=math.sqrt(8.64 / 35.71) / 1.8288,
    hinge_fraction=0.8, cs_span_start=0.8, cs_span_end=1.0,
    n_span=20, n_chord=8, n_chord_surface=2, n_elements=40, n_modes=6,
    mach_numbers=(0.0,), speed_of_sound=SEA_LEVEL_SPEED_OF_SOUND,
    k_values=(0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0, 2.5, 3.0),
    b_ref=0.9144, sweep_mode="velocity", fixed_density=SEA_LEVEL_DENSITY, aero="strip",
)

#: the same wing with doublet-lattice aerodynamics (20 × 8 panels, 2 chordwise on the surface), the
#: medium task's wing
GOLAND_DLM = dataclasses.replace(GOLAND, name="goland-dlm", aero="dlm",
                                 description="Goland wing (Goland 1945), outboard 20 % span flap, doublet lattice")
