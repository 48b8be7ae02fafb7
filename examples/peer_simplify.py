#!/usr/bin/env python3
"""A peer for `simplify_bench`: fast-simplification (Sp4cerat's Fast Quadric Mesh
Simplification, `pip install fast-simplification numpy`) on the same binary PLY frame.

usage: peer_simplify.py FRAME.ply TARGET_VERTICES [RUNS]

Prints one JSON object: vertices in and out, median time of RUNS (default 5). Run it
beside `cargo run --release --example simplify_bench -- --target T --k 0 FRAME.ply` for a
ratio measured in the same hour. The peer moves vertices to optimal positions, works in
single precision and checks no link condition, so it is a speed reference, not an
equal: hkt-track keeps a subset of the file's vertices and the mesh's topology.
"""
import json
import sys
import time

import fast_simplification
import numpy as np


def read_ply(path):
    """Binary little-endian PLY with double x, y, z and uchar/int triangle lists (what
    `hkt-track simulate` writes)."""
    data = open(path, "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().split("\n")
    if "format binary_little_endian 1.0" not in header:
        sys.exit(f"{path}: not a binary little-endian PLY")
    count = {l.split()[1]: int(l.split()[2]) for l in header if l.startswith("element")}
    nv, nf = count["vertex"], count["face"]
    v = np.frombuffer(data, dtype="<f8", count=3 * nv, offset=end).reshape(-1, 3)
    face = np.dtype([("n", "u1"), ("i", "<i4", (3,))])
    f = np.frombuffer(data, dtype=face, count=nf, offset=end + 24 * nv)
    if not (f["n"] == 3).all():
        sys.exit(f"{path}: not all faces are triangles")
    return v.astype(np.float32), f["i"].astype(np.int32)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    path, target = sys.argv[1], int(sys.argv[2])
    runs = int(sys.argv[3]) if len(sys.argv) > 3 else 5
    v, f = read_ply(path)
    times, out = [], None
    for _ in range(runs):
        t = time.perf_counter()
        out = fast_simplification.simplify(v, f, target_reduction=1 - target / len(v))
        times.append(1e3 * (time.perf_counter() - t))
    times.sort()
    print(json.dumps({"peer": "fast-simplification " + fast_simplification.__version__,
                      "mesh": path, "vertices": len(v), "out_vertices": len(out[0]),
                      "median_ms": times[len(times) // 2]}))


if __name__ == "__main__":
    main()
