#!/usr/bin/env python3
"""CSV parsing: numpy loadtxt and pandas read_csv against swinglab, one run, one file.

Usage: bench/peers/parse_peers.py BUILD_DIR [SAMPLES]   (default SAMPLES: 500000)

Writes a simulated rotation log with `swinglab simulate` (the canonical CSV:
shortest round-trip digits, ten columns, two comment lines; 500,000 samples are
about 100 MB) to a temporary file and parses it with
- numpy.loadtxt (float64, the comment lines skipped), what a script would use;
- pandas.read_csv with its C engine, when python3-pandas is installed;
- swinglab's parse_log: bench_parse's BM_ParseFile (the file read into memory,
  then parsed with one thread per core, as `import` and the server parse a
  stored log), BM_ParseFileOneThread (the same on one thread, like the peers)
  and BM_ParseFileStreamed (read from the file 1 MiB at a time on one thread,
  as `swinglab analyze FILE` does).
Every figure is wall time per parse, median of 3 (run it on an idle machine:
the two-thread figure needs the second core); the file is in the page cache
for all of them (it is read once before the first timing). Needs
Debian's python3-numpy (scripts/install-deps.sh --bench; python3-pandas is
optional).
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def wall_s(call, repeats=3):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def swinglab_s(build_dir, path):
    env = dict(os.environ, SWINGLAB_BENCH_CSV=path)
    out = subprocess.run([f"{build_dir}/bench/bench_parse", "--benchmark_filter=BM_ParseFile",
                          "--benchmark_format=json"],
                         check=True, capture_output=True, text=True, env=env).stdout
    result = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("error_occurred"):
            sys.exit(f"{b['name']}: {b.get('error_message')}")
        result[b["name"].split("/")[0]] = b["real_time"] / 1e3  # the benchmark's unit is ms
    return result


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    build_dir = sys.argv[1]
    samples = int(sys.argv[2]) if len(sys.argv) > 2 else 500_000
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "swing.csv")
        subprocess.run([f"{build_dir}/cli/swinglab", "simulate", "--samples", str(samples),
                        "--pitch", "2", "--roll", "-1", "-o", path], check=True)
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            f.read()  # into the page cache, for every reader alike
        rows = {}
        ours = swinglab_s(build_dir, path)
        rows["swinglab parse_log, in memory, a thread per core"] = ours["BM_ParseFile"]
        rows["swinglab parse_log, in memory, 1 thread"] = ours["BM_ParseFileOneThread"]
        rows["swinglab parse_log, streamed from the file"] = ours["BM_ParseFileStreamed"]
        # skiprows counts the comment lines too: two comments and the header.
        loadtxt = lambda: np.loadtxt(path, delimiter=",", comments="#", skiprows=3)
        assert loadtxt().shape[0] == samples
        rows["numpy loadtxt"] = wall_s(loadtxt)
        try:
            import pandas as pd
            read_csv = lambda: pd.read_csv(path, comment="#", engine="c")
            assert len(read_csv()) == samples
            rows["pandas read_csv (C engine)"] = wall_s(read_csv)
        except ImportError:
            print("pandas not installed: its row is left out")
    print(f"{size / 1e6:.1f} MB, {samples} samples")
    print(f"{'parser':<50} {'s':>7} {'MB/s':>8} {'vs numpy':>9}")
    for name, seconds in rows.items():
        print(f"{name:<50} {seconds:>7.3f} {size / 1e6 / seconds:>8.1f} "
              f"{rows['numpy loadtxt'] / seconds:>9.2f}")


if __name__ == "__main__":
    main()
