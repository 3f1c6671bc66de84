#!/usr/bin/env python3
"""Per-surface comparison of penumbra images against the Mitsuba reference.

    regions.py OUTDIR/SCENE [IMAGE.exr ...]

Reads SCENE/scene.json and SCENE/mitsuba_ref.exr (written by run.sh), casts
one ray per pixel centre through camera 1 to find which polygon each pixel
shows, and prints, per polygon with enough pixels (edge pixels left out), the
mean ratio image/reference per channel, and each polygon's share of the
squared error. IMAGE defaults to SCENE/penumbra.exr. Emitter pixels are
masked as in mitsuba_compare.py (emitters-only render, dilated by a pixel).
"""

import json
import os
import sys

import numpy as np

import mitsuba as mi

mi.set_variant("scalar_rgb")
import mitsuba_compare as mc  # noqa: E402  (needs the variant set)


def polygon_ids(data):
    cam = data["camera"]
    w, h = int(cam["width"]), int(cam["height"])
    eye = np.asarray(cam["eye"], float)
    fwd = np.asarray(cam["target"], float) - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(np.asarray(cam.get("up", [0, 1, 0]), float), fwd)
    right /= np.linalg.norm(right)
    up = np.cross(fwd, right)
    t = np.tan(np.radians(cam["fov"]) / 2)  # horizontal fov
    ys, xs = np.mgrid[0:h, 0:w]
    sx = ((xs + 0.5) / w * 2 - 1) * t
    sy = (1 - (ys + 0.5) / h * 2) * t * h / w
    d = fwd + sx[..., None] * (-right) + sy[..., None] * up
    d /= np.linalg.norm(d, axis=2, keepdims=True)
    depth = np.full((h, w), np.inf)
    ids = np.full((h, w), -1)
    for p in data["polygons"]:
        v = np.asarray(p["vertices"], float)
        n = np.asarray(p["normal"], float)
        den = d @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = ((v[0] - eye) @ n) / den
        hit = np.isfinite(dist) & (dist > 1e-9) & (dist < depth)
        if not hit.any():
            continue
        x = eye + d * dist[..., None]
        for k in range(len(v)):
            a, b = v[k], v[(k + 1) % len(v)]
            hit &= (np.cross(b - a, x - a) @ n) >= -1e-9
        depth[hit] = dist[hit]
        ids[hit] = p["id"]
    # Interior pixels: all four neighbours show the same polygon.
    inner = ids.copy()
    for shift in [(1, 0), (-1, 0), (0, 1), (0, -1)]:
        inner[np.roll(ids, shift, (0, 1)) != ids] = -1
    return ids, inner


def main():
    folder = sys.argv[1]
    images = sys.argv[2:] or [os.path.join(folder, "penumbra.exr")]
    with open(os.path.join(folder, "scene.json")) as f:
        data = json.load(f)
    ref = mc.load_exr(os.path.join(folder, "mitsuba_ref.exr"))
    emit = mi.load_dict(mc.build_scene(data, folder, data["camera"], emitters_only=True))
    em, _ = mc.render(emit, 16, 7)
    mask = ~mc.dilate(em.max(axis=2) > 0)
    ids, inner = polygon_ids(data)
    for path in images:
        img = mc.load_exr(path)
        sq = ((img - ref) ** 2).sum(axis=2)
        sq[~mask] = 0
        total = sq.sum()
        err = np.sqrt(np.mean(((img - ref) ** 2)[mask]) / np.mean((ref ** 2)[mask]))
        ratio = np.mean(img[mask]) / np.mean(ref[mask])
        print(f"{path}: raw rel RMS {err * 100:.2f}%, mean ratio {ratio:.4f}")
        rows = []
        for p in data["polygons"]:
            m = (inner == p["id"]) & mask
            if m.sum() < 20:
                continue
            r = img[m].mean(axis=0) / np.maximum(ref[m].mean(axis=0), 1e-12)
            share = sq[(ids == p["id"]) & mask].sum() / total
            rows.append((share, p["id"], int(m.sum()), np.mean(img[m]) / np.mean(ref[m]), r))
        edge = sq[(inner == -1) & (ids >= 0) & mask].sum() / total
        rows.sort(key=lambda row: -row[0])
        print("  polygon  pixels  pen/ref  (r/g/b)              share of squared error")
        for share, pid, npx, mean, r in rows[:25]:
            print(f"  {pid:7d} {npx:7d}  {mean:7.3f}  ({r[0]:.3f}/{r[1]:.3f}/{r[2]:.3f})  {share * 100:5.1f}%")
        print(f"  edge pixels (neighbours on another polygon): {edge * 100:.1f}% of squared error")


if __name__ == "__main__":
    main()
