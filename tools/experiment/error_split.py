#!/usr/bin/python3
"""Splits the model method's force error of `ropegrip experiment --out DIR`
into a bias and a scatter, grasp by grasp (docs/sensing.md, section 6,
"What the error is made of").

For each grasp CSV in DIR, over the samples the experiment scores (true
force above 5 % of the peak), it prints
  - per finger: mean |relative error|, the mean signed error (the bias) and
    the scatter left after a 21-sample running mean (high-pass, r.m.s.);
  - the paper's measure (the three fingers' mean against the mean true
    force): the same, and the mean |error| of the first 40 samples and of
    the rest.
Standard library only: /usr/bin/python3 tools/experiment/error_split.py DIR
"""
import csv
import glob
import math
import os
import sys


def number(text):
    try:
        return float(text)
    except ValueError:
        return 0.0  # an empty estimate (finger not in contact) reads 0 N


def columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, body = rows[0], rows[1:]
    return {name: [number(r[i]) for r in body] for i, name in enumerate(header)}


def scored(true, estimate):
    peak = max(true) if true else 0.0
    return [(e - t) / t for t, e in zip(true, estimate) if t > 0.05 * peak and t > 0.0]


def split(signed):
    n = len(signed)
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    mean_abs = sum(abs(x) for x in signed) / n
    bias = sum(signed) / n
    half = 10
    high = []
    for k in range(half, n - half):
        window = signed[k - half:k + half + 1]
        high.append(signed[k] - sum(window) / len(window))
    scatter = math.sqrt(sum(x * x for x in high) / len(high)) if high else float("nan")
    return mean_abs, bias, scatter


def main():
    if len(sys.argv) != 2 or not os.path.isdir(sys.argv[1]):
        sys.exit("usage: error_split.py DIR (a `ropegrip experiment --out DIR` directory)")
    files = sorted(glob.glob(os.path.join(sys.argv[1], "grasp_*.csv")))
    if not files:
        sys.exit(f"error_split.py: no grasp_*.csv in {sys.argv[1]}: expected the output of "
                 "`ropegrip experiment --out DIR`")
    print("%-20s %-34s %-34s %-34s | paper's measure: mean  first40  rest  bias  scatter (%%)"
          % ("grasp", "finger 1: mean bias scatter (%)", "finger 2", "finger 3"))
    all_fingers, all_average = [], []
    for path in files:
        c = columns(path)
        cells, true_sum, est_sum = [], None, None
        for f in (1, 2, 3):
            true = c[f"f{f}_true_force_n"]
            est = c[f"f{f}_model_force_n"]
            signed = scored(true, est)
            all_fingers += signed
            cells.append("%6.2f %6.2f %6.2f" % tuple(100 * v for v in split(signed)))
            true_sum = true if true_sum is None else [a + b for a, b in zip(true_sum, true)]
            est_sum = est if est_sum is None else [a + b for a, b in zip(est_sum, est)]
        average = scored(true_sum, est_sum)
        all_average += average
        mean_abs, bias, scatter = split(average)
        first = sum(abs(x) for x in average[:40]) / max(1, len(average[:40]))
        rest = sum(abs(x) for x in average[40:]) / max(1, len(average[40:]))
        print("%-20s %-34s %-34s %-34s | %5.2f %6.2f %6.2f %6.2f %6.2f"
              % (os.path.basename(path), cells[0], cells[1], cells[2], 100 * mean_abs,
                 100 * first, 100 * rest, 100 * bias, 100 * scatter))
    print("overall: per finger %.3f %%, paper's measure %.3f %%"
          % (100 * sum(abs(x) for x in all_fingers) / len(all_fingers),
             100 * sum(abs(x) for x in all_average) / len(all_average)))


if __name__ == "__main__":
    main()
