#!/usr/bin/env python3
"""Ellipse fit: scikit-image EllipseModel and OpenCV fitEllipse against swinglab, one run.

Usage: bench/peers/fit_peers.py BUILD_DIR [N ...]   (default N: 1000000 10000000)
       bench/peers/fit_peers.py --accuracy [SEEDS]  (default SEEDS: 200)

The points are the ones bench_fit times: the Table 1 "soft iron (2)" ellipse
(centre (-104, 558.5), semi-axes 6550.9 and 6218.3, phi 0.3 rad) with 0.5% Gaussian
noise, N samples over one turn. swinglab's figures are bench_fit's BM_FitEllipse/N
(the direct fit with its covariance and coverage, on every core: the default
FitOptions::threads) and BM_FitEllipseOneThread/N (the calling thread alone),
run from this script so that all are measured under the same machine load. Every
figure is wall time, the median of a few calls: CPU time would hide swinglab's
second thread, and count BLAS threads of the peers' that do run in parallel.
Needs Debian's python3-numpy, python3-skimage and python3-opencv
(scripts/install-deps.sh --bench).

--accuracy: the heading RMS of RobustFit's cases (test/analysis/robust_fit_test.cpp:
720 samples from 30 deg, 0.5% Gaussian noise of the mean radius per axis, the
soft iron (2) ellipse or Rx/Ry 1.56), compensated with each fit, against the
true heading, about its mean, as a ratio to the true ellipse's; the mean over
SEEDS numpy seeds. Fits: scikit-image's and OpenCV's, an orthogonal-distance
least-squares fit (scipy, from scikit-image's: the maximum-likelihood fit), and
the Cramer-Rao ratio sqrt(1 + e^2 / truth^2), e the heading RMS that the
orthogonal distances' sigma^2 (J'J)^-1 propagates to the samples' compensated
headings: what no unbiased fit of the samples can beat.
"""
import json
import math
import statistics
import subprocess
import sys
import time

import numpy as np


def points(n, seed=42):
    rng = np.random.default_rng(seed)
    t = 2.0 * math.pi * np.arange(n) / n
    u, v = 6550.9 * np.cos(t), 6218.3 * np.sin(t)
    c, s = math.cos(0.3), math.sin(0.3)
    noise = 0.005 * 6384.6
    x = -104.0 + c * u - s * v + rng.normal(0.0, noise, n)
    y = 558.5 + s * u + c * v + rng.normal(0.0, noise, n)
    return np.column_stack([x, y])


def wall_ms(call, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(1e3 * (time.perf_counter() - start))
    return statistics.median(times)


ACCURACY_CASES = [  # name, turns, (cx, cy, rx, ry, phi)
    ("full turn", 1.0, (-104.0, 558.5, 6550.9, 6218.3, 0.3)),
    ("half turn", 0.5, (-104.0, 558.5, 6550.9, 6218.3, 0.3)),
    ("half turn, Rx/Ry 1.56", 0.5, (1200.0, -800.0, 6250.0, 4000.0, 0.4)),
]


def swing(turns, ellipse, rng, n=720, noise=0.005, start_deg=30.0):
    """Samples of a level swing (heading clockwise, field (cos psi, -sin psi) in the body) and the true headings."""
    cx, cy, rx, ry, phi = ellipse
    psi = np.radians(start_deg + 360.0 * turns * np.arange(n) / n)
    c, s = math.cos(phi), math.sin(phi)
    rotation = np.array([[c, -s], [s, c]])
    xy = rotation @ np.diag([rx, ry]) @ rotation.T @ np.vstack([np.cos(psi), -np.sin(psi)])
    xy += np.array([[cx], [cy]]) + noise * 0.5 * (rx + ry) * rng.standard_normal((2, n))
    return xy, np.degrees(psi)


def headings_deg(xy, ellipse):
    """swinglab's compensation: R(phi) diag(1, rx/ry) R(-phi) (p - c), heading atan2(-y, x)."""
    cx, cy, rx, ry, phi = ellipse
    c, s = math.cos(phi), math.sin(phi)
    rotation = np.array([[c, -s], [s, c]])
    q = rotation @ np.diag([1.0, rx / ry]) @ rotation.T @ (xy - np.array([[cx], [cy]]))
    return np.degrees(np.arctan2(-q[1], q[0]))


def heading_rms_deg(xy, truth_deg, ellipse):
    error = np.remainder(headings_deg(xy, ellipse) - truth_deg + 180.0, 360.0) - 180.0
    return float(np.sqrt(np.mean((error - error.mean()) ** 2)))


def orthogonal_distances(ellipse, xy, iterations=12):
    """Signed distance of each point from the ellipse, from its foot point (Newton on the angle)."""
    cx, cy, rx, ry, phi = ellipse
    c, s = math.cos(phi), math.sin(phi)
    u = c * (xy[0] - cx) + s * (xy[1] - cy)
    v = -s * (xy[0] - cx) + c * (xy[1] - cy)
    t = np.arctan2(v * rx, u * ry)
    for _ in range(iterations):
        ex, ey, tx, ty = rx * np.cos(t), ry * np.sin(t), -rx * np.sin(t), ry * np.cos(t)
        t = t - ((ex - u) * tx + (ey - v) * ty) / (tx * tx + ty * ty - (ex - u) * ex - (ey - v) * ey)
    distance = np.hypot(u - rx * np.cos(t), v - ry * np.sin(t))
    return np.sign((u / rx) ** 2 + (v / ry) ** 2 - 1.0) * distance


def cramer_rao_excess_deg(turns, ellipse, noise=0.005):
    """Heading RMS (about its mean) that sigma^2 (J'J)^-1 of the orthogonal distances propagates to the samples."""
    xy, _ = swing(turns, ellipse, np.random.default_rng(0), noise=0.0)
    p = np.array(ellipse)
    steps = [1e-3, 1e-3, 1e-3, 1e-3, 1e-7]
    jacobian = np.empty((xy.shape[1], 5))
    heading = np.empty((xy.shape[1], 5))
    for k, h in enumerate(steps):
        dp = np.zeros(5)
        dp[k] = h
        jacobian[:, k] = (orthogonal_distances(p + dp, xy) - orthogonal_distances(p - dp, xy)) / (2 * h)
        change = np.remainder(headings_deg(xy, p + dp) - headings_deg(xy, p - dp) + 180.0, 360.0) - 180.0
        heading[:, k] = np.radians(change) / (2 * h)
    sigma = noise * 0.5 * (ellipse[2] + ellipse[3])
    covariance = sigma**2 * np.linalg.inv(jacobian.T @ jacobian)
    centred = heading - heading.mean(axis=0)
    return math.degrees(math.sqrt(np.mean(np.einsum("ij,jk,ik->i", centred, covariance, centred))))


def accuracy(seeds):
    import cv2
    from scipy.optimize import least_squares
    from skimage.measure import EllipseModel

    print(f"heading RMS as a ratio to the true ellipse's, mean over {seeds} seeds (0.5% noise, 720 samples)")
    print(f"{'case':<24} {'truth deg':>9} {'scikit-image':>12} {'OpenCV':>8} {'orthogonal LS':>13} {'Cramer-Rao':>10}")
    for name, turns, ellipse in ACCURACY_CASES:
        sums = np.zeros(4)
        for seed in range(1, seeds + 1):
            xy, truth_deg = swing(turns, ellipse, np.random.default_rng(seed))
            model = EllipseModel()
            model.estimate(xy.T)
            direct = np.array(model.params)
            (ocx, ocy), (width, height), angle = cv2.fitEllipse(xy.T.astype(np.float32))
            opencv = (ocx, ocy, width / 2.0, height / 2.0, math.radians(angle))
            orthogonal = least_squares(lambda q: orthogonal_distances(q, xy), direct, method="lm").x
            sums += [heading_rms_deg(xy, truth_deg, e) for e in (ellipse, direct, opencv, orthogonal)]
        truth = sums[0] / seeds
        excess = cramer_rao_excess_deg(turns, ellipse)
        ratios = sums[1:] / sums[0]
        print(f"{name:<24} {truth:>9.4f} {ratios[0]:>12.4f} {ratios[1]:>8.4f} {ratios[2]:>13.4f} "
              f"{math.sqrt(1.0 + (excess / truth) ** 2):>10.4f}")


def swinglab_ms(build_dir, sizes):
    """{(benchmark, N): median wall ms} for BM_FitEllipse and BM_FitEllipseOneThread."""
    pattern = "BM_FitEllipse(OneThread)?/(" + "|".join(str(n) for n in sizes) + ")$"
    out = subprocess.run([f"{build_dir}/bench/bench_fit", f"--benchmark_filter={pattern}",
                          "--benchmark_format=json", "--benchmark_repetitions=3",
                          "--benchmark_report_aggregates_only=true"],
                         check=True, capture_output=True, text=True).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            name, n = b["run_name"].split("/")
            result[(name, int(n))] = b["real_time"]  # ms: the benchmark's unit
    return result


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    if sys.argv[1] == "--accuracy":
        accuracy(int(sys.argv[2]) if len(sys.argv) > 2 else 200)
        return
    import cv2
    from skimage.measure import EllipseModel

    sizes = [int(a) for a in sys.argv[2:]] or [1_000_000, 10_000_000]
    ours = swinglab_ms(sys.argv[1], sizes)
    print(f"{'N':>10} {'swinglab ms':>12} {'1 thread ms':>12} {'skimage ms':>11} {'OpenCV ms':>10} "
          f"{'skimage/swinglab':>17} {'(1 thread)':>10} {'OpenCV/swinglab':>16} {'(1 thread)':>10}")
    for n in sizes:
        xy = points(n)
        xy32 = xy.astype(np.float32)  # fitEllipse takes float32 or int points
        repeats = 5 if n <= 1_000_000 else 3
        model = EllipseModel()
        sk = wall_ms(lambda: model.estimate(xy), repeats)
        cv = wall_ms(lambda: cv2.fitEllipse(xy32), repeats)
        all_cores, one = ours[("BM_FitEllipse", n)], ours[("BM_FitEllipseOneThread", n)]
        print(f"{n:>10} {all_cores:>12.2f} {one:>12.2f} {sk:>11.2f} {cv:>10.2f} "
              f"{sk / all_cores:>17.2f} {sk / one:>10.2f} {cv / all_cores:>16.2f} {cv / one:>10.2f}")


if __name__ == "__main__":
    main()
