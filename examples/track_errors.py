#!/usr/bin/env python3
"""Where tracks go wrong: each track's exported point against its birth point, by age and by frame.

usage: track_errors.py OUT TRUTH_DIR [TEMPLATE_OBJ]

OUT is a tracker output folder (`hkt-track run` / `watch`: OUT/frames/*.tracks.json), TRUTH_DIR
the simulator's folder with frame_NNNN.truth next to the frames, TEMPLATE_OBJ the rest body the
truth refers to (default: data/makehuman/notoes.obj of this repository). For every feature after
its track's first observation it measures the distance, on the rest template, between the true
point of the exported vertex and the true point of the track's first observation, over
sqrt(template area); more than 0.05 is "wrong" (the radius `hkt-track score` uses, here by straight
line on the rest body rather than geodesic, so slightly looser on curved parts). It prints the
wrong share by track age, by source, by frame (tracks born on the first frame apart from later
ones), and how many wrong points came with a jump of more than 5 % from the track's previous
point (a jump) rather than gradually (drift). Needs numpy.
"""
import glob
import json
import os
import struct
import sys

import numpy as np


def read_obj(path):
    verts, faces = [], []
    for line in open(path):
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            idx = [int(x.split("/")[0]) - 1 for x in line.split()[1:]]
            for k in range(1, len(idx) - 1):
                faces.append([idx[0], idx[k], idx[k + 1]])
    return np.array(verts), np.array(faces)


def read_truth(path):
    """The simulator's truth file: per vertex, a template triangle and barycentrics."""
    b = open(path, "rb").read()
    if b[:8] != b"HKTTRUTH":
        sys.exit(f"{path}: not a truth file")
    tv, tt, n = struct.unpack("<III", b[24:36])
    rec = np.dtype([("tri", "<u4"), ("b1", "<f4"), ("b2", "<f4"), ("near", "<u4")])
    return tv, tt, np.frombuffer(b[36 : 36 + n * 16], dtype=rec)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, truth_dir = sys.argv[1], sys.argv[2]
    here = os.path.dirname(os.path.abspath(__file__))
    template = sys.argv[3] if len(sys.argv) > 3 else os.path.join(here, "..", "data", "makehuman", "notoes.obj")
    tv_pos, tf = read_obj(template)
    area = 0.5 * np.linalg.norm(
        np.cross(tv_pos[tf[:, 1]] - tv_pos[tf[:, 0]], tv_pos[tf[:, 2]] - tv_pos[tf[:, 0]]), axis=1
    ).sum()
    unit = np.sqrt(area)

    def point(tr, v):
        r = tr[v]
        t = tf[r["tri"]]
        b1, b2 = float(r["b1"]), float(r["b2"])
        return (1 - b1 - b2) * tv_pos[t[0]] + b1 * tv_pos[t[1]] + b2 * tv_pos[t[2]]

    birth, last, rows = {}, {}, []
    files = sorted(glob.glob(os.path.join(out, "frames", "*.tracks.json")))
    if not files:
        sys.exit(f"{out}/frames: no *.tracks.json")
    for f in files:
        d = json.load(open(f))
        fr = d["frame"]
        tv, tt, tr = read_truth(os.path.join(truth_dir, f"frame_{fr:04d}.truth"))
        if tv != len(tv_pos) or tt != len(tf):
            sys.exit(f"{template}: {len(tv_pos)} vertices / {len(tf)} triangles, the truth says {tv} / {tt}")
        for x in d["features"]:
            t, p = x["track"], point(tr, x["vertex"])
            if t not in birth:
                birth[t], last[t] = (fr, p), p
                continue
            err = np.linalg.norm(p - birth[t][1]) / unit
            jump = np.linalg.norm(p - last[t]) / unit
            rows.append((fr, fr - birth[t][0], birth[t][0], err, jump, x["source"]))
            last[t] = p
    if not rows:
        sys.exit("no feature after its track's first observation")
    fr, age, born, err, jump = (np.array([r[i] for r in rows], dtype=float) for i in range(5))
    src = np.array([r[5] for r in rows])
    wrong = err > 0.05
    print(f"track-frames {len(rows)}, wrong (> 5 % of sqrt(area) from the birth point) {wrong.mean():.3f}")
    for lo, hi in [(1, 1), (2, 3), (4, 7), (8, 15), (16, 10**9)]:
        m = (age >= lo) & (age <= hi)
        if m.any():
            print(f"  age {lo}-{hi if hi < 10**9 else 'on'}: n={m.sum()} wrong {wrong[m].mean():.3f}, median error {np.median(err[m]):.4f}")
    for s in sorted(set(src)):
        m = src == s
        print(f"  source {s}: n={m.sum()} wrong {wrong[m].mean():.3f}")
    first = born.min()
    print("by frame (tracks born on the first frame | born later):")
    for f0 in range(int(fr.min()), int(fr.max()) + 1, 3):
        m = (fr >= f0) & (fr < f0 + 3)
        a, b = m & (born == first), m & (born > first)
        wa = f"{wrong[a].mean():.3f}" if a.any() else "-"
        wb = f"{wrong[b].mean():.3f}" if b.any() else "-"
        print(f"  frames {f0}-{f0 + 2}: first-born n={a.sum()} wrong {wa} | later n={b.sum()} wrong {wb}")
    if wrong.any():
        print(f"wrong points that came with a jump > 5 %: {np.mean(jump[wrong] > 0.05):.3f}; "
              f"with less than 2 % from the previous point (drift): {np.mean(jump[wrong] < 0.02):.3f}")


if __name__ == "__main__":
    main()
