#!/usr/bin/env python3
"""Derive the compact body assets shipped in data/makehuman/ from the MakeHuman/anny files.

Usage: python3 derive.py SRC_DIR   (SRC_DIR holds notoes.obj, rig.default.json,
weights.default.json, notoes_to_legacy_vertex_index.txt, walkcycle_female.json)
Writes rig.json, weights.bin, walk.json next to this script; notoes.obj is copied verbatim.
"""
import json, os, shutil, struct, sys

src = sys.argv[1]
here = os.path.dirname(os.path.abspath(__file__))

# --- weights mapped onto notoes vertex numbering -------------------------------------------
legacy_of = [int(l) for l in open(os.path.join(src, "notoes_to_legacy_vertex_index.txt"))]
notoes_of = {l: i for i, l in enumerate(legacy_of)}
W = json.load(open(os.path.join(src, "weights.default.json")))["weights"]
per = [[] for _ in legacy_of]
for bone, lst in W.items():
    for vi, w in lst:
        if vi in notoes_of and w >= 1e-3:  # tiny weights move nothing visibly
            per[notoes_of[vi]].append((w, bone))
used = {b for l in per for _, b in l}

# --- rig: used bones and their ancestors, parents before children ---------------------------
rig = json.load(open(os.path.join(src, "rig.default.json")))
keep = set()
for b in used | {"root"}:
    while b:
        keep.add(b)
        b = rig[b].get("parent")
order = []
def visit(b):
    if b in order:
        return
    p = rig[b].get("parent")
    if p:
        visit(p)
    order.append(b)
for b in sorted(keep):
    visit(b)
index = {b: i for i, b in enumerate(order)}
r6 = lambda v: [round(x, 6) for x in v]
bones = [
    {
        "name": b,
        "parent": rig[b].get("parent") or None,
        "head": r6(rig[b]["head"]["default_position"]),
        "tail": r6(rig[b]["tail"]["default_position"]),
        "roll": round(rig[b]["roll"], 6),
    }
    for b in order
]
json.dump({"coordinates": "Blender armature space, Z up, -Y front, metres",
           "bones": bones}, open(os.path.join(here, "rig.json"), "w"), separators=(",", ":"))

with open(os.path.join(here, "weights.bin"), "wb") as f:
    f.write(b"HKTW" + struct.pack("<III", 1, len(per), len(order)))
    for l in per:
        l.sort(reverse=True)
        s = sum(w for w, _ in l)
        f.write(struct.pack("<B", len(l)))
        for w, b in l:
            f.write(struct.pack("<BH", index[b], max(1, round(65535 * w / s))))

# --- walk cycle: one Bezier f-curve per (bone, channel, component) --------------------------
walk = json.load(open(os.path.join(src, "walkcycle_female.json")))["animation_data"]
curves = {}
for bone, frames in walk.items():
    for fr in sorted(frames, key=int):
        for chan, d in frames[fr].items():
            if chan == "scale":  # all ones in this file
                continue
            for i, (v, m) in enumerate(zip(d["values"], d["metadata"])):
                assert m["interpolation"] == "BEZIER"
                # handles are absolute (frame, value) points, as in Blender
                key = [int(fr), v, m["handle_left"][0], m["handle_left"][1],
                       m["handle_right"][0], m["handle_right"][1]]
                curves.setdefault((bone, chan, i), []).append([round(x, 6) for x in key])
out = [{"bone": b, "channel": c, "index": i, "keys": k} for (b, c, i), k in sorted(curves.items())]
json.dump({"source": "walkcycle_female.json (MPFB2, CC0)", "frame_rate": 24, "period_frames": 40,
           "curves": out}, open(os.path.join(here, "walk.json"), "w"), separators=(",", ":"))

shutil.copy(os.path.join(src, "notoes.obj"), os.path.join(here, "notoes.obj"))
for lic in ["LICENSE-CC0.md", "LICENSE-anny-Apache-2.0.txt"]:
    shutil.copy(os.path.join(src, lic), os.path.join(here, lic))
print(len(order), "bones;", sum(len(l) for l in per), "weights;", len(out), "curves")
