#!/usr/bin/env python3
"""Check hkt-track's operators against libigl's python bindings on the same mesh.

usage: check_libigl.py MESH [HKT_TRACK_BINARY]

Runs `hkt-track eigs MESH --k 10 --export-matrices DIR` for barycentric and Voronoi mass,
reads L.mtx / M.mtx, and compares with `-igl.cotmatrix(V, F)` and
`igl.massmatrix(V, F, BARYCENTRIC | VORONOI)` computed by libigl on the same vertices
and faces (read back from the mesh hkt-track loaded, via scipy-independent OFF/OBJ
parsing by libigl itself). Prints one JSON object with the max abs differences relative
to the max abs entry; exits non-zero if any exceeds 1e-10.

Also compares the lowest eigenvalues with robust_laplacian (Sharp & Crane 2020) for the
`--operator robust` variant, as a plausibility check (different intrinsic meshes: only
close, not equal).
"""
import json
import os
import subprocess
import sys
import tempfile

import igl
import numpy as np
import scipy.io
import scipy.sparse as sp


def export(binary, mesh, mass, operator="cotan"):
    d = tempfile.mkdtemp(prefix="hkt_igl_")
    out = subprocess.run(
        [binary, "eigs", mesh, "--k", "10", "--mass", mass, "--operator", operator,
         "--export-matrices", d, "--json"],
        check=True, capture_output=True, text=True).stdout
    L = sp.csc_matrix(scipy.io.mmread(os.path.join(d, "L.mtx")))
    M = sp.csc_matrix(scipy.io.mmread(os.path.join(d, "M.mtx")))
    return L, M, json.loads(out)


def rel(a, b):
    a = sp.csc_matrix(a)
    b = sp.csc_matrix(b)
    d = abs(a - b).max()
    return float(d / max(abs(b).max(), 1e-300))


def main():
    mesh = sys.argv[1]
    binary = sys.argv[2] if len(sys.argv) > 2 else "hkt-track"
    V, F = igl.read_triangle_mesh(mesh)
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    res = {"mesh": mesh, "vertices": int(V.shape[0]), "faces": int(F.shape[0])}
    Lh, Mb, info = export(binary, mesh, "barycentric")
    if info["vertices"] != V.shape[0] or info["faces"] != F.shape[0]:
        res["note"] = "hkt-track clean-up changed the mesh; comparison skipped"
        print(json.dumps(res))
        sys.exit(2)
    Li = -igl.cotmatrix(V, F)
    res["cotmatrix_rel_diff"] = rel(Lh, Li)
    res["massmatrix_barycentric_rel_diff"] = rel(
        Mb, igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC))
    _, Mv, _ = export(binary, mesh, "voronoi")
    res["massmatrix_voronoi_rel_diff"] = rel(
        Mv, igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI))
    try:
        import robust_laplacian
        from scipy.sparse.linalg import eigsh
        Lr, Mr = robust_laplacian.mesh_laplacian(V, F)
        ev_r = np.sort(eigsh(Lr, k=10, M=Mr, sigma=-1e-8)[0])
        _, _, info_r = export(binary, mesh, "barycentric", "robust")
        ev_h = np.array(info_r["eigenvalues"])
        res["robust_vs_robust_laplacian_eig_rel_diff"] = float(
            np.max(np.abs(ev_h[1:] - ev_r[1:]) / ev_r[1:]))
    except ImportError:
        res["robust_laplacian"] = "not installed"
    print(json.dumps(res))
    worst = max(res["cotmatrix_rel_diff"], res["massmatrix_barycentric_rel_diff"],
                res["massmatrix_voronoi_rel_diff"])
    sys.exit(0 if worst <= 1e-10 else 1)


if __name__ == "__main__":
    main()
