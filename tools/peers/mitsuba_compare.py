#!/usr/bin/env python3
"""Compare penumbra against Mitsuba 3 (issue 7 item 4).

For each scene folder written by export_scene.rhai (scene.json, penumbra.exr),
builds the same scene in Mitsuba 3 (one-sided diffuse polygons, one-sided
area emitters of radiance E/pi, a pinhole camera with penumbra's horizontal
fov), renders a converged reference with the path tracer, and measures

  * the relative RMS difference of penumbra's image from the reference,
    excluding pixels that see an emitter;
  * the wall time Mitsuba needs (spp ladder 1, 2, 4, ...) to reach
    penumbra's error, against penumbra's total time;
  * the time of one more view (penumbra: a render of the solved mesh;
    Mitsuba: a render of the second camera at the matched spp).

Usage: mitsuba_compare.py OUTDIR SCENE [SCENE ...] [--ref-seconds S] ...
Writes OUTDIR/SCENE/mitsuba_*.exr|png, OUTDIR/results.csv, OUTDIR/report.md.
"""

import argparse
import csv
import json
import math
import os
import sys
import time

import numpy as np

import mitsuba as mi


def pick_variant(requested):
    order = [requested] if requested else ["llvm_ad_rgb", "scalar_rgb"]
    for v in order:
        if v not in mi.variants():
            continue
        try:
            mi.set_variant(v)
            # A tiny render proves the JIT backend works (an old libLLVM
            # fails here: DRJIT_LIBLLVM_PATH should name LLVM >= 16).
            s = mi.load_dict({"type": "scene", "sensor": {"type": "perspective",
                              "film": {"type": "hdrfilm", "width": 4, "height": 4}},
                              "e": {"type": "constant"}, "i": {"type": "path"}})
            np.array(mi.render(s, spp=1))
            return v
        except Exception as e:  # noqa: BLE001
            print(f"variant {v} unusable: {e}", file=sys.stderr)
    raise SystemExit("no usable Mitsuba variant")


# --------------------------------------------------------------------------
# Scene translation


def fan(poly):
    """Convex polygon (CCW about its normal) → triangles, same orientation."""
    v = np.asarray(poly["vertices"], dtype=np.float64)
    n = np.asarray(poly["normal"], dtype=np.float64)
    tris = []
    for k in range(1, len(v) - 1):
        t = np.array([v[0], v[k], v[k + 1]])
        c = np.cross(t[1] - t[0], t[2] - t[0])
        if np.linalg.norm(c) < 1e-14:
            continue  # degenerate sliver of a fan
        if np.dot(c, n) < 0:
            raise ValueError(f"polygon {poly['id']}: fan triangle faces backwards "
                             "(polygon not convex or not CCW)")
        tris.append(t)
    return tris


def write_ply(path, tris):
    tris = np.asarray(tris, dtype=np.float32).reshape(-1, 3)
    nt = len(tris) // 3
    with open(path, "wb") as f:
        f.write((f"ply\nformat binary_little_endian 1.0\nelement vertex {len(tris)}\n"
                 "property float x\nproperty float y\nproperty float z\n"
                 f"element face {nt}\nproperty list uchar int vertex_indices\nend_header\n"
                 ).encode())
        f.write(tris.astype("<f4").tobytes())
        faces = np.empty(nt, dtype=[("n", "u1"), ("i", "<i4", 3)])
        faces["n"] = 3
        faces["i"] = np.arange(nt * 3, dtype=np.int32).reshape(nt, 3)
        f.write(faces.tobytes())


def look_at(cam):
    return mi.ScalarTransform4f().look_at(origin=cam["eye"], target=cam["target"],
                                          up=cam.get("up", [0, 1, 0]))


def sensor_dict(cam):
    return {
        "type": "perspective",
        "fov": float(cam["fov"]),
        "fov_axis": "x",  # penumbra's fov is horizontal
        "near_clip": 1e-3,
        "far_clip": 1e4,
        "to_world": look_at(cam),
        "sampler": {"type": "independent"},
        "film": {
            "type": "hdrfilm",
            "width": int(cam["width"]),
            "height": int(cam["height"]),
            "pixel_format": "rgb",
            # penumbra averages samples uniformly over the pixel square
            "rfilter": {"type": "box"},
        },
    }


def build_scene(data, folder, cam, emitters_only=False, max_depth=100):
    """Mitsuba scene dict: one PLY per material group."""
    groups = {}
    for p in data["polygons"]:
        key = (tuple(p["reflectance"]), tuple(p["emission"]))
        groups.setdefault(key, []).extend(fan(p))
    mesh_dir = os.path.join(folder, "mitsuba_meshes")
    os.makedirs(mesh_dir, exist_ok=True)
    d = {"type": "scene",
         "integrator": {"type": "path", "max_depth": 1 if emitters_only else max_depth,
                        "hide_emitters": False},
         "sensor": sensor_dict(cam)}
    for i, ((rho, e), tris) in enumerate(sorted(groups.items())):
        fn = os.path.join(mesh_dir, f"group{i}.ply")
        write_ply(fn, tris)
        refl = [0.0, 0.0, 0.0] if emitters_only else [float(c) for c in rho]
        shape = {"type": "ply", "filename": fn, "face_normals": True,
                 "bsdf": {"type": "diffuse",
                          "reflectance": {"type": "rgb", "value": refl}}}
        if max(e) > 0:
            # area emitters are one-sided (front = the triangle normal);
            # exitance E of a Lambertian emitter is radiance E/pi.
            shape["emitter"] = {"type": "area",
                                "radiance": {"type": "rgb",
                                             "value": [float(c) / math.pi for c in e]}}
        d[f"group{i}"] = shape
    return d


# --------------------------------------------------------------------------
# Images and metrics


def load_exr(path):
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def save_exr(path, img):
    mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32)).write(path)


def save_png(path, img, scale):
    from PIL import Image
    x = np.clip(img * scale, 0, 1)
    x = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    Image.fromarray((x * 255 + 0.5).astype(np.uint8)).save(path)


def render(scene, spp, seed):
    t = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)[..., :3]
    return img, time.perf_counter() - t


def sq_err(a, b, mask):
    return float(np.mean(((a - b) ** 2)[mask]))


class Metric:
    """Relative RMS over unmasked pixels (all channels), with the reference's
    own Monte Carlo variance subtracted (estimated from two independent
    halves)."""

    def __init__(self, ref, ref_var, mask):
        self.ref, self.ref_var, self.mask = ref, ref_var, mask
        self.norm = math.sqrt(float(np.mean((ref ** 2)[mask])))

    def raw(self, img):
        return math.sqrt(sq_err(img, self.ref, self.mask)) / self.norm

    def __call__(self, img):
        return math.sqrt(max(sq_err(img, self.ref, self.mask) - self.ref_var, 0.0)) / self.norm


def dilate(m):
    out = m.copy()
    out[1:, :] |= m[:-1, :]
    out[:-1, :] |= m[1:, :]
    out[:, 1:] |= m[:, :-1]
    out[:, :-1] |= m[:, 1:]
    return out


# --------------------------------------------------------------------------


def compare(name, outdir, args):
    folder = os.path.join(outdir, name)
    with open(os.path.join(folder, "scene.json")) as f:
        data = json.load(f)
    cam, cam2 = data["camera"], data["camera2"]
    pen = load_exr(os.path.join(folder, "penumbra.exr"))
    tm = data["timing"]
    pen_total = tm["discontinuities"] + tm["global_pass"] + tm["local_pass"] + tm["render"]
    print(f"\n== {name}: {len(data['polygons'])} polygons, {pen.shape[1]}x{pen.shape[0]}, "
          f"penumbra total {pen_total:.3f} s (render {tm['render']:.3f} s, view 2 "
          f"{tm['render_view2']:.3f} s)", flush=True)

    scene = mi.load_dict(build_scene(data, folder, cam, max_depth=args.max_depth))
    emit = mi.load_dict(build_scene(data, folder, cam, emitters_only=True))
    render(scene, 1, 999)  # warm-up: JIT compilation is not counted below
    render(emit, 1, 999)

    # Pixels that see an emitter (any coverage), dilated by one pixel.
    em, _ = render(emit, 16, 7)
    mask_emit = dilate(em.max(axis=2) > 0)
    mask = ~mask_emit

    # Converged reference: chunks alternately into two independent halves
    # until the time budget or the spp cap is reached.
    halves = [np.zeros_like(pen), np.zeros_like(pen)]
    counts = [0, 0]
    chunk, seed, t_ref = args.ref_chunk, 1000, 0.0
    while (t_ref < args.ref_seconds and sum(counts) < args.ref_max_spp) or min(counts) == 0:
        k = 0 if counts[0] <= counts[1] else 1
        img, dt = render(scene, chunk, seed)
        seed += 1
        halves[k] += img * chunk
        counts[k] += chunk
        t_ref += dt
    a, b = halves[0] / counts[0], halves[1] / counts[1]
    ref_spp = counts[0] + counts[1]
    ref = (halves[0] + halves[1]) / ref_spp
    # Var(mean of all) ≈ mean((a − b)²) · n_a n_b / (n_a + n_b)²
    ref_var = sq_err(a, b, mask) * counts[0] * counts[1] / ref_spp ** 2
    metric = Metric(ref, ref_var, mask)
    ref_noise = math.sqrt(ref_var) / metric.norm
    print(f"reference: {ref_spp} spp in {t_ref:.1f} s ({t_ref / ref_spp * 1000:.1f} ms/spp), "
          f"its own noise {ref_noise * 100:.2f}% rel RMS; {mask_emit.mean() * 100:.1f}% "
          "pixels masked (emitters)", flush=True)
    save_exr(os.path.join(folder, "mitsuba_ref.exr"), ref)

    # Penumbra's error and its systematic parts.
    err_pen = metric(pen)
    k_scale = float(np.sum((pen * ref)[mask]) / np.sum((ref ** 2)[mask]))
    err_scaled = metric(pen / k_scale) if k_scale > 0 else float("nan")
    flipped = {"left-right": pen[:, ::-1], "up-down": pen[::-1, :]}
    flip_err = {k: metric(v) for k, v in flipped.items()}
    mean_ratio = float(np.mean(pen[mask]) / np.mean(ref[mask]))
    print(f"penumbra: rel RMS {err_pen * 100:.2f}% (raw {metric.raw(pen) * 100:.2f}%), "
          f"mean ratio pen/ref {mean_ratio:.4f}, best scale {k_scale:.4f} -> "
          f"{err_scaled * 100:.2f}%; flipped: " +
          ", ".join(f"{k} {v * 100:.1f}%" for k, v in flip_err.items()), flush=True)

    # Images to look at: penumbra | reference | |difference| ×4.
    scale = 0.18 / max(float(np.mean(ref[mask])), 1e-12)
    diff = np.abs(pen - ref) * 4
    diff[mask_emit] = 0
    save_png(os.path.join(folder, "compare.png"), np.concatenate([pen, ref, diff], axis=1), scale)

    # spp ladder.
    ladder = []
    spp = 1
    hit = None
    while spp <= args.ladder_max_spp:
        img, dt = render(scene, spp, 10 + spp)
        e = metric(img)
        ladder.append((spp, dt, e))
        print(f"  mitsuba {spp:5d} spp: {dt:8.3f} s  rel RMS {e * 100:6.2f}%", flush=True)
        if e <= err_pen and hit is None:
            hit = len(ladder) - 1
            break
        if dt > args.ladder_seconds:
            break
        spp *= 2
    # Time to reach penumbra's error: interpolate log(err) against log(time)
    # between the bracketing rungs, or extrapolate with err ∝ 1/sqrt(time)
    # from the last rung.
    extrapolated = False
    if hit is not None and hit > 0:
        (s0, t0, e0), (s1, t1, e1) = ladder[hit - 1], ladder[hit]
        if e0 > e1 > 0:
            f = (math.log(e0) - math.log(err_pen)) / (math.log(e0) - math.log(e1))
            t_match = math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
            spp_match = s0 * (s1 / s0) ** f
        else:
            t_match, spp_match = t1, s1
    elif hit == 0:
        t_match, spp_match = ladder[0][1], 1
    else:
        s1, t1, e1 = ladder[-1]
        ratio = (e1 / err_pen) ** 2 if err_pen > 0 else float("inf")
        t_match, spp_match = t1 * ratio, s1 * ratio
        extrapolated = True
    print(f"mitsuba reaches penumbra's {err_pen * 100:.2f}% at ~{spp_match:.0f} spp, "
          f"{t_match:.2f} s{' (extrapolated)' if extrapolated else ''}; penumbra "
          f"{pen_total:.2f} s -> {t_match / pen_total:.1f}x", flush=True)

    # One more view: Mitsuba renders camera 2 at the matched spp (a path
    # tracer keeps nothing between views); penumbra renders its mesh.
    spp2 = max(1, int(round(spp_match)))
    scene2 = mi.load_dict(build_scene(data, folder, cam2, max_depth=args.max_depth))
    render(scene2, 1, 999)
    if spp2 <= args.ladder_max_spp * 2:
        img2, t_view2 = render(scene2, spp2, 77)
        save_exr(os.path.join(folder, "mitsuba_view2.exr"), img2)
        view2_note = f"{spp2} spp measured"
    else:
        _, t1 = render(scene2, args.ladder_max_spp, 77)
        t_view2 = t1 * spp2 / args.ladder_max_spp
        view2_note = f"{spp2} spp scaled from {args.ladder_max_spp}"
    print(f"one more view: mitsuba {t_view2:.2f} s ({view2_note}), penumbra "
          f"{tm['render_view2']:.3f} s -> {t_view2 / tm['render_view2']:.0f}x", flush=True)

    with open(os.path.join(folder, "ladder.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spp", "seconds", "rel_rms"])
        w.writerows(ladder)

    return {
        "scene": name,
        "polygons": len(data["polygons"]),
        "width": pen.shape[1], "height": pen.shape[0],
        "penumbra_samples": data.get("samples", 4),
        "pen_disc_s": tm["discontinuities"], "pen_global_s": tm["global_pass"],
        "pen_local_s": tm["local_pass"], "pen_render_s": tm["render"],
        "pen_total_s": pen_total, "pen_view2_s": tm["render_view2"],
        "pen_rel_rms": err_pen, "pen_rel_rms_raw": metric.raw(pen),
        "mean_ratio": mean_ratio, "best_scale": k_scale, "rel_rms_after_scale": err_scaled,
        "flip_lr_rel_rms": flip_err["left-right"], "flip_ud_rel_rms": flip_err["up-down"],
        "ref_spp": ref_spp, "ref_s": t_ref, "ref_noise": ref_noise,
        "masked_fraction": float(mask_emit.mean()),
        "mi_spp_match": spp_match, "mi_time_match_s": t_match, "extrapolated": extrapolated,
        "speedup": t_match / pen_total, "mi_view2_s": t_view2,
        "view2_speedup": t_view2 / tm["render_view2"],
    }


def report(rows, outdir, variant, args):
    keys = list(rows[0].keys())
    with open(os.path.join(outdir, "results.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    head = ("| scene | polygons | penumbra rel RMS | mean ratio pen/ref | reference (spp, own noise) "
            "| penumbra total s | Mitsuba s to same error (spp) | speed-up | one more view: penumbra s "
            "| Mitsuba s | view speed-up |")
    lines = [head, "|" + "|".join(["---"] * 11) + "|"]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['polygons']} | {r['pen_rel_rms'] * 100:.2f}% | {r['mean_ratio']:.3f} "
            f"| {r['ref_spp']}, {r['ref_noise'] * 100:.2f}% | {r['pen_total_s']:.2f} "
            f"| {r['mi_time_match_s']:.2f} ({r['mi_spp_match']:.0f}{', extrap.' if r['extrapolated'] else ''}) "
            f"| {r['speedup']:.1f}× | {r['pen_view2_s']:.3f} | {r['mi_view2_s']:.2f} "
            f"| {r['view2_speedup']:.0f}× |")
    table = "\n".join(lines)
    print("\n" + table)
    with open(os.path.join(outdir, "report.md"), "w") as f:
        f.write(f"# penumbra vs Mitsuba 3 ({mi.__version__}, {variant})\n\n")
        f.write(f"Machine: {os.cpu_count()} cores. Path tracer: `path`, max_depth {args.max_depth}, "
                "independent sampler, box pixel filter. Relative RMS over pixels that see no "
                "emitter, all channels, with the reference's own noise subtracted.\n\n")
        f.write(table + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("outdir")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--variant", default=None)
    ap.add_argument("--ref-seconds", type=float, default=180.0,
                    help="wall-time budget of each converged reference")
    ap.add_argument("--ref-max-spp", type=int, default=65536)
    ap.add_argument("--ref-chunk", type=int, default=64)
    ap.add_argument("--ladder-max-spp", type=int, default=1024)
    ap.add_argument("--ladder-seconds", type=float, default=60.0,
                    help="stop the spp ladder after a rung that took this long")
    ap.add_argument("--max-depth", type=int, default=100)
    args = ap.parse_args()
    variant = pick_variant(args.variant)
    print(f"Mitsuba {mi.__version__}, variant {variant}")
    rows = [compare(name, args.outdir, args) for name in args.scenes]
    report(rows, args.outdir, variant, args)


if __name__ == "__main__":
    main()
