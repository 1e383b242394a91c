"""Readers of granflow's plain-text outputs, shared by the benchmark and
validation scripts: CSV files with a header row (numeric columns as float
arrays, others as lists of strings) and `key value` summary files
(granflow_dem_cg_chute's PREFIX_summary.txt)."""
import csv

import numpy as np


def read_csv(path):
    with open(path) as f:
        r = csv.reader(f)
        head = next(r)
        rows = [row for row in r if row]
    cols = {}
    for k, h in enumerate(head):
        vals = [row[k] for row in rows]
        try:
            cols[h] = np.array([float(v) for v in vals])
        except ValueError:
            cols[h] = vals
    return cols


def read_summary(path):
    out = {}
    with open(path) as f:
        for line in f:
            k, v = line.split()
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out
