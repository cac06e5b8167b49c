#!/usr/bin/env python3
"""Ellipse fit: scikit-image EllipseModel and OpenCV fitEllipse against swinglab, one run.

Usage: bench/peers/fit_peers.py BUILD_DIR [N ...]   (default N: 1000000 10000000)

The points are the ones bench_fit times: the Table 1 "soft iron (2)" ellipse
(centre (-104, 558.5), semi-axes 6550.9 and 6218.3, phi 0.3 rad) with 0.5% Gaussian
noise, N samples over one turn. swinglab's figure is bench_fit's BM_FitEllipse/N
(the direct fit with its covariance and coverage, CPU time), run from this script
so that all three are measured under the same machine load; each peer is timed
as the median of a few calls (process CPU time). Needs Debian's python3-numpy,
python3-skimage and python3-opencv (scripts/install-deps.sh --bench).
"""
import json
import math
import statistics
import subprocess
import sys
import time

import cv2
import numpy as np
from skimage.measure import EllipseModel


def points(n, seed=42):
    rng = np.random.default_rng(seed)
    t = 2.0 * math.pi * np.arange(n) / n
    u, v = 6550.9 * np.cos(t), 6218.3 * np.sin(t)
    c, s = math.cos(0.3), math.sin(0.3)
    noise = 0.005 * 6384.6
    x = -104.0 + c * u - s * v + rng.normal(0.0, noise, n)
    y = 558.5 + s * u + c * v + rng.normal(0.0, noise, n)
    return np.column_stack([x, y])


def cpu_ms(call, repeats):
    times = []
    for _ in range(repeats):
        start = time.process_time()
        call()
        times.append(1e3 * (time.process_time() - start))
    return statistics.median(times)


def swinglab_ms(build_dir, sizes):
    pattern = "BM_FitEllipse/(" + "|".join(str(n) for n in sizes) + ")$"
    out = subprocess.run([f"{build_dir}/bench/bench_fit", f"--benchmark_filter={pattern}",
                          "--benchmark_format=json", "--benchmark_repetitions=3",
                          "--benchmark_report_aggregates_only=true"],
                         check=True, capture_output=True, text=True).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            n = int(b["run_name"].split("/")[1])
            result[n] = b["cpu_time"]  # ms: the benchmark's unit
    return result


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    sizes = [int(a) for a in sys.argv[2:]] or [1_000_000, 10_000_000]
    ours = swinglab_ms(sys.argv[1], sizes)
    print(f"{'N':>10} {'swinglab ms':>12} {'skimage ms':>11} {'OpenCV ms':>10} {'skimage/swinglab':>17} {'OpenCV/swinglab':>16}")
    for n in sizes:
        xy = points(n)
        xy32 = xy.astype(np.float32)  # fitEllipse takes float32 or int points
        repeats = 5 if n <= 1_000_000 else 3
        model = EllipseModel()
        sk = cpu_ms(lambda: model.estimate(xy), repeats)
        cv = cpu_ms(lambda: cv2.fitEllipse(xy32), repeats)
        print(f"{n:>10} {ours[n]:>12.2f} {sk:>11.2f} {cv:>10.2f} {sk / ours[n]:>17.2f} {cv / ours[n]:>16.2f}")


if __name__ == "__main__":
    main()
