#!/usr/bin/env python3
"""Peer measurement for bench_eigs: scipy's eigsh on the same matrices.

usage: peer_scipy.py DIR K RUNS   (DIR holds L.mtx and M.mtx written by hkt-track)

Runs `eigsh(L, k=K, M=M, sigma=-1e-8)` (shift-invert, ARPACK, default tol = machine
precision) RUNS times and prints one JSON object: median wall and CPU time (all threads,
as its BLAS may use several), the eigenvalues and the
same residual checks hkt-track applies (max relative residual with the same floor, and
M-orthonormality error), so the two answers are compared on equal terms.
"""
import json
import sys
import time

import numpy as np
import scipy
import scipy.io
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh


def main():
    d, k, runs = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    t = time.perf_counter()
    L = sp.csc_matrix(scipy.io.mmread(f"{d}/L.mtx"))
    M = sp.csc_matrix(scipy.io.mmread(f"{d}/M.mtx"))
    load_ms = (time.perf_counter() - t) * 1e3
    times = []
    cpu = []
    vals = vecs = None
    for _ in range(runs):
        t = time.perf_counter()
        c = time.process_time()
        vals, vecs = eigsh(L, k=k, M=M, sigma=-1e-8)
        times.append((time.perf_counter() - t) * 1e3)
        cpu.append((time.process_time() - c) * 1e3)
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    m = M.diagonal()
    R = L @ vecs - (m[:, None] * vecs) * vals[None, :]
    floor = 1e-3 * abs(vals[-1])
    denom = np.maximum(np.abs(vals), floor) * np.linalg.norm(m[:, None] * vecs, axis=0)
    rel = np.linalg.norm(R, axis=0) / denom
    G = vecs.T @ (m[:, None] * vecs)
    print(json.dumps({
        "peer": f"scipy {scipy.__version__} eigsh(L, k, M, sigma=-1e-8)",
        "n": L.shape[0], "k": k, "runs": runs,
        "median_eigsh_ms": float(np.median(times)), "times_ms": times,
        "median_eigsh_cpu_ms": float(np.median(cpu)),
        "mtx_read_ms": load_ms,
        "max_rel_residual": float(rel.max()),
        "orthogonality_error": float(np.abs(G - np.eye(k)).max()),
        "eigenvalues": [float(v) for v in vals],
    }))


if __name__ == "__main__":
    main()
