"""Benchmark the online servo-lag measurement (``wary.controller.service.lag``): cost and accuracy.

Prints one JSON object. Commands are a 2 cm circle at 5 cm/s, one per 2 ms tick; the "arm" shows
each command ``lag`` s later, with a 1 mm offset and 30 um of noise; a measurement arrives every
tick. For each true lag: the tracker's estimate, and the cost of :meth:`LagTracker.measured` per
call (median, p99, and the median of the calls that ran a fit). Baseline in the same run: the
cost of :meth:`StateEstimator.estimate`, the per-tick work the measurement sits beside, and the
share of the 2 ms tick that the slowest fits take.

    python bench/lag.py [--seconds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
from wary.controller.service.estimator import StateEstimator
from wary.controller.service.lag import LagTracker

TICK = 0.002


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per lag")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    t = np.arange(0.0, args.seconds, TICK)
    a = 2.5 * t
    x = 0.02 * np.stack([np.cos(a), np.sin(a)], axis=1)
    results, costs, fit_costs, base = [], [], [], []
    for lag in (0.0, 0.003, 0.01, 0.03, 0.06, 0.09):
        tr = LagTracker()
        est = StateEstimator(0.003, 0.03)
        tr.reset(x[0], t[0] - 1.0)
        est.reset(x[0], t[0] - 1.0)
        for i in range(len(t)):
            tr.command(t[i], x[i])
            est.record(t[i], x[i])
            arr = t[i] + 1e-4
            j = int(np.searchsorted(t, arr - lag, side="right")) - 1
            m = (x[max(j, 0)] + 0.001 + rng.normal(0.0, 3e-5, 2)) if j >= 0 else x[0]
            n_fits = tr.fits
            t0 = time.perf_counter()
            tr.measured(arr, m)
            dt = time.perf_counter() - t0
            costs.append(dt)
            if tr.fits > n_fits:  # this call ran a fit
                fit_costs.append(dt)
            t0 = time.perf_counter()
            est.estimate(x[i], m, arr, TICK)
            base.append(time.perf_counter() - t0)
        e = tr.estimate
        results.append({"lag_ms": round(1000 * lag, 1), "estimate_ms": None if e is None else round(1000 * e, 2),
                        "error_ms": None if e is None else round(1000 * (e - lag), 2),
                        "fits": tr.fits, "accepted": tr.accepted})
    us = 1e6 * np.array(costs)
    fit_us = 1e6 * np.array(fit_costs)
    base_us = 1e6 * np.array(base)
    print(json.dumps({
        "bench": "lag",
        "per_lag": results,
        "max_abs_error_ms": max(abs(r["error_ms"]) for r in results if r["error_ms"] is not None),
        "measured_us_p50": round(float(np.median(us)), 2),
        "measured_us_p99": round(float(np.percentile(us, 99)), 2),
        "fit_us_p50": round(float(np.median(fit_us)), 1),
        "fit_us_p99": round(float(np.percentile(fit_us, 99)), 1),
        "amortised_us_per_measurement": round(float(np.mean(us)), 2),
        "baseline_estimate_us_p50": round(float(np.median(base_us)), 2),
        "ratio_amortised_to_baseline": round(float(np.mean(us) / np.median(base_us)), 2),
        "fit_p99_share_of_tick": round(float(np.percentile(fit_us, 99)) / (1e6 * TICK), 3),
        "cpus": os.cpu_count(),
        "loadavg_1min": round(os.getloadavg()[0], 2),
    }))


if __name__ == "__main__":
    main()
