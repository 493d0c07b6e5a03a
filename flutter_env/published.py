"""The paper's published numbers (REFERENCE.md section 1), in SI units, for comparisons.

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

FULL_STATE_Q0 = {"rms_delta_deg": 15.50, "rms_rate_deg_s": 211.0, "flutter_damping": 0.19}
PARTIAL_STATE = {"rms_delta_deg": 4.95, "rms_rate_deg_s": 275.9, "flutter_damping": 0.15}
WEIGHTED_R_SWEEP = {"Q": 2e5, "R_min": 1e3}
WEIGHTED_Q_SWEEP = {"Q_min": 1.5e5, "rms_delta_deg": 3.66}
