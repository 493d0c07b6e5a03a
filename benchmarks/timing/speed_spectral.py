"""Speed of the gust-response analysis on the default wing.

    python -m benchmarks.timing.speed_spectral [--json]

Reports the time of one rms (one output, one law, one condition) by Eq. 17 and by the
Lyapunov solve, a frequency response over 2000 frequencies, and the von Kármán filter fit
(first call; later calls are memoised).  Goal (turbulence issue): one rms ≤ 20 ms on 2 cores.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.linalg

from benchmarks.timing._timing import best_of, print_results
from flutter_env.analysis.gust import GustSpec, fit_von_karman_normalised
from flutter_env.analysis.spectral import default_band, frequency_response, rms_eq17, rms_lyapunov
from flutter_env.wings import NEWSOM


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    m = NEWSOM.model(0.9)
    ss = m.state_space(1.5 * m.flutter().qbar)
    X = scipy.linalg.solve_continuous_are(ss.A, ss.B, np.zeros_like(ss.A), np.eye(1))
    K = -(ss.B.T @ X)
    band = default_band(m.structure.natural_frequencies)
    fit_von_karman_normalised.cache_clear()
    t = time.perf_counter()
    gust = GustSpec("von_karman", ss.velocity, band=band)
    gust.filter()
    fit_s = time.perf_counter() - t
    om = np.linspace(0.1, band, 2000)
    res = {
        "rms_eq17_s": best_of(lambda: rms_eq17(ss, K, ["delta"], gust, band), 20),
        "rms_lyapunov_band_s": best_of(lambda: rms_lyapunov(ss, K, ["delta"], gust, band), 20),
        "frequency_response_2000_s": best_of(lambda: frequency_response(ss, K, ["delta", "delta_rate"], om), 20),
        "von_karman_fit_first_call_s": fit_s,
    }
    res["goal_rms_s"] = 0.020
    res["meets_goal"] = res["rms_eq17_s"] <= 0.020 and res["rms_lyapunov_band_s"] <= 0.020
    print_results(res, args.json, "ms")

if __name__ == "__main__":
    main()
