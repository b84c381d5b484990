#!/usr/bin/env python3
"""Compares two raw RGBA float32 frames written by `tvray render --out X.raw`
(the GPU's and PoCL's image of the same frame, say) and prints the maximum
absolute difference and RMSE per channel. Standard library only."""
import array
import json
import math
import sys


def load(path):
    with open(path[:-4] + ".json") as f:
        meta = json.load(f)
    data = array.array("f")
    with open(path, "rb") as f:
        data.frombytes(f.read())
    if sys.byteorder != "little":
        data.byteswap()
    n = meta["width"] * meta["height"] * 4
    if len(data) != n:
        sys.exit(f"{path}: has {len(data)} floats, sidecar says {n}")
    return meta, data


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: compare_raw.py A.raw B.raw")
    (ma, a), (mb, b) = load(sys.argv[1]), load(sys.argv[2])
    if (ma["width"], ma["height"]) != (mb["width"], mb["height"]):
        sys.exit("images differ in size")
    report = {}
    for c, name in enumerate("rgba"):
        diffs = [abs(a[i] - b[i]) for i in range(c, len(a), 4)]
        report[name] = {"max_abs": max(diffs), "rmse": math.sqrt(sum(d * d for d in diffs) / len(diffs))}
    print(json.dumps({"a": sys.argv[1], "b": sys.argv[2], "per_channel": report}))


if __name__ == "__main__":
    main()
