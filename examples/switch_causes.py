#!/usr/bin/env python3
"""Why identity switches happen: the reference objects' own tracks, frame by frame.

usage: switch_causes.py OUT TRUTH_DIR [TEMPLATE_OBJ]

OUT is a tracker output folder (OUT/frames/*.tracks.json), TRUTH_DIR the simulator's folder
with frame_NNNN.truth next to the frames, TEMPLATE_OBJ the rest body (default:
data/makehuman/notoes.obj of this repository). The objects are the first frame's features (the
reference's), as in `hkt-track score`. It prints, over all later object-frames, whether the
object's own track was reported within the 5 % radius of the object, reported outside it, or
missing (with the object's surface point in view or hidden: some vertex's true point within
0.3 r of it); then every switch (the CLEAR MOT rule of `hkt-track score`) by cause (the old
track moved out of the radius / absent), by who held the object before and after (its own
track, another reference-born track, a track born later) and, for absent ones, whether the old
track is ever reported again; last, the tracks born after the first frame by how far (in
the frame) they were born from the nearest older track's point, and whether that older track
was the same surface point (its first point within r of the new one's). Distances are
straight lines on the rest template (`hkt-track score` uses geodesics, so counts differ a
little). Needs numpy. Session 18 (docs/measurements.md, Tracker) used it on the demo's capture.
"""
import collections
import glob
import importlib.util
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location("track_errors", os.path.join(HERE, "track_errors.py"))
te = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(te)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, truth_dir = sys.argv[1], sys.argv[2]
    template = sys.argv[3] if len(sys.argv) > 3 else os.path.join(HERE, "..", "data", "makehuman", "notoes.obj")
    tv, tf = te.read_obj(template)
    area = 0.5 * np.linalg.norm(np.cross(tv[tf[:, 1]] - tv[tf[:, 0]], tv[tf[:, 2]] - tv[tf[:, 0]]), axis=1).sum()
    r = 0.05 * np.sqrt(area)

    def points(tr):
        t = tf[tr["tri"]]
        b1 = tr["b1"].astype(float)[:, None]
        b2 = tr["b2"].astype(float)[:, None]
        return (1 - b1 - b2) * tv[t[:, 0]] + b1 * tv[t[:, 1]] + b2 * tv[t[:, 2]]

    files = sorted(glob.glob(os.path.join(out, "frames", "*.tracks.json")))
    if len(files) < 2:
        sys.exit(f"{out}/frames: fewer than two *.tracks.json")
    frames = []
    for f in files:
        d = json.load(open(f))
        _, _, tr = te.read_truth(os.path.join(truth_dir, f"frame_{d['frame']:04d}.truth"))
        p = points(tr)
        feats = [(x["track"], p[x["vertex"]], np.array(x["position"])) for x in d["features"]]
        frames.append((p, [(t, q) for t, q, _ in feats], dict((t, q) for t, q, _ in feats), feats))
    objects = frames[0][1]
    ref_born = {t for t, _ in objects}
    reported_on = collections.defaultdict(set)
    for i, (_, feats, _, _) in enumerate(frames):
        for t, _ in feats:
            reported_on[t].add(i)

    def who(t, own_track):
        return "own" if t == own_track else ("reference-born" if t in ref_born else "born later")

    own = collections.Counter()
    causes = collections.Counter()
    for own_track, o in objects:
        last = None
        for i, (p, feats, at, _) in enumerate(frames[1:], start=1):
            if own_track in at:
                own["reported, within r" if np.linalg.norm(at[own_track] - o) <= r else "reported, outside r"] += 1
            else:
                seen = np.min(np.linalg.norm(p - o, axis=1)) < 0.3 * r
                own["missing, in view" if seen else "missing, hidden"] += 1
            dist = [(np.linalg.norm(x - o), t) for t, x in feats]
            near = [x for x in dist if x[0] <= r]
            best = min(near)[1] if near else None
            last_d = min((d for d, t in dist if t == last), default=None) if last is not None else None
            cover = last if last_d is not None and last_d <= r else best
            if cover is None:
                continue
            if last is not None and cover != last:
                if last_d is not None:
                    kind = "moved away"
                else:
                    again = any(j > i for j in reported_on[last])
                    kind = "absent, reported again later" if again else "absent, never reported again"
                causes[(kind, who(last, own_track) + " -> " + who(cover, own_track))] += 1
            last = cover
    total = sum(own.values())
    print(f"{len(objects)} objects, {total} object-frames after the first")
    for k, v in own.most_common():
        print(f"  own track {k}: {v} ({100 * v / total:.1f} %)")
    print(f"{sum(causes.values())} switches")
    for (kind, holders), v in causes.most_common():
        print(f"  {v:4d}  {kind:30s} {holders}")

    # Births after the first frame: distance (frame coordinates, / sqrt(area) of the
    # template, as the tracker's gaps) to the nearest track already born, and whether
    # that track's first point lies within r of the new track's true point.
    first_point = {t: q for t, q in frames[0][1]}
    bins = [0.01, 0.02, 0.03, 0.05, 0.1, float("inf")]
    born = collections.Counter()
    same = collections.Counter()
    for _, _, _, feats in frames[1:]:
        older = [(t, x) for t, _, x in feats if t in first_point]
        for t, q, x in feats:
            if t in first_point or not older:
                continue
            d, nearest = min((np.linalg.norm(x - y), u) for u, y in older)
            b = next(b for b in bins if d / np.sqrt(area) < b)
            born[b] += 1
            same[b] += np.linalg.norm(first_point[nearest] - q) <= r
        for t, q, _ in feats:
            first_point.setdefault(t, q)
    print(f"{sum(born.values())} tracks born after the first frame, by distance to the nearest older track's point (/ sqrt(area)):")
    lo = 0.0
    for b in bins:
        if born[b]:
            print(f"  {lo:.2f}-{b:.2f}: {born[b]}, the older track the same point for {same[b]}")
        lo = b


if __name__ == "__main__":
    main()
