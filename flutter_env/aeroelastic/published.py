"""The paper's published numbers (Newsom, active flutter suppression by optimal control), in SI units, for comparisons.

US-unit origins: 6.57 deg and 656.60 deg/s per m/s are 2 deg and 200 deg/s per ft/s; the
1.83 m/s sizing gust is 6 ft/s; 8.618 kPa is 180 lb/ft².
"""

from __future__ import annotations

FLUTTER_QBAR_RFA = {0.9: 5003.0, 0.7: 6368.0}  # Pa, root locus of the rational fit
FLUTTER_OMEGA = {0.9: 70.0, 0.7: 72.5}  # rad/s
FLUTTER_QBAR_CONVENTIONAL = {0.9: 4908.0, 0.7: 6512.0}  # Pa
CLOSED_LOOP_SEARCH_QBAR = 8618.0  # Pa, closed-loop root loci searched to here, no flutter found
DESIGN_MARGIN = 1.5  # design q̄ = 1.5 × open-loop flutter q̄

ALLOWABLE_RMS_DELTA_DEG = 6.57  # per m/s rms gust
ALLOWABLE_RMS_RATE_DEG_S = 656.60
SIZING_GUST_M_S = 1.83
POSITION_LIMIT_DEG = 12.0  # allowable rms × sizing gust
RATE_LIMIT_DEG_S = 1200.0

FULL_STATE_Q0 = {"rms_delta_deg": 15.50, "rms_delta_rate_deg_s": 211.0, "flutter_damping": 0.19}
PARTIAL_STATE = {"rms_delta_deg": 4.95, "rms_delta_rate_deg_s": 275.9, "flutter_damping": 0.15}
WEIGHTED_R_SWEEP = {"Q": 2e5, "R_min": 1e3}
WEIGHTED_Q_SWEEP = {"Q_min": 1.5e5, "rms_delta_deg": 3.66}

#: Table 1: open-loop eigenvalues at the design condition (1/s), upper half plane, in the
#: paper's order (the first pair is the flutter mode); and the five real (lag) roots.
TABLE1_COMPLEX = {
    0.9: ((13.909, 70.004), (-34.916, 82.734), (-10.836, 180.614), (-13.645, 264.739), (-15.775, 373.305)),
    0.7: ((19.742, 73.050), (-44.139, 71.282), (-18.186, 179.110), (-11.632, 256.692), (-21.729, 367.315)),
}
TABLE1_REAL = {
    0.9: (-43.742, -55.903, -56.721, -57.351, -59.706),
    0.7: (-35.667, -44.384, -44.658, -44.836, -46.212),
}
#: Table 3: closed-loop eigenvalues with the partial-state gains, upper half plane (the
#: first pair is the flutter mode), and the real roots.
TABLE3_COMPLEX = {
    0.9: ((-8.795, 57.707), (-45.161, 86.456), (-10.700, 180.513), (-13.653, 264.689), (-15.314, 373.445),
          (-46.519, 33.385)),
    0.7: ((-16.024, 61.519), (-60.178, 81.449), (-17.947, 178.983), (-11.548, 256.785), (-21.332, 367.960),
          (-28.655, 28.334)),
}
TABLE3_REAL = {0.9: (-56.098, -56.708, -57.629), 0.7: (-44.465, -44.636, -44.960)}
NATURAL_FREQUENCIES_HZ = (5.92, 59.30)  # first and fifth of the five modes used
