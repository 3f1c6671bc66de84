// Paper Figure 3: RMS and maximum error of the direct illumination on a
// floor against an exact reference, vs the number of elements, for
// discontinuity-driven and regular subdivision (global pass, piecewise
// constant leaves), on log-log axes.
//
// The default scene is the paper's (Figures 3-4): a 6 × 6 m floor
// (ρ = 0.5), a pyramid standing on it (base 2 × 2 m turned 25° about the
// vertical, so its D0 edges are not aligned with the regular subdivision's
// axes; apex 2.5 m) and two small triangular sources at 4 m. Sources and
// pyramid are black and the floor cannot see itself, so the floor's
// radiosity is exactly its direct illumination B(x) = ρ·Σ E·F_vis(x),
// computed here independently of the library: F_vis is the point-to-polygon
// form factor (Lambert's contour formula) of the source minus that of the
// source ∩ the pyramid's shadow seen from x on the source plane. The pyramid
// is convex, so that shadow is convex: the apex projected from x, swept
// along the directions from x to the base corners (the base lies on the
// floor, so those rays never rise); a Sutherland–Hodgman clip gives the
// hidden part. Under the pyramid B = 0. The script checks the contour
// formula against Howell's corner formula for an unoccluded square.
//
// Variants (ARGS[0]): "pyramid" (default), "floating" (a 0.6 m square
// occluder at 0.3 m under a 1 × 1 m source: only D1/D2 boundaries), "wall"
// (a thin 0.8 × 0.4 m wall standing on the floor: one D0 segment).
// Errors are divided by the floor's maximum exact radiosity (the paper
// scaled the maximum brightness to 1) and sampled at the centres of an
// N × N grid (the paper: vertices of a 400 × 400 grid).
//
// Writes out/paper/fig3/ (fig3_<variant>/ for the others): fig3.csv, a
// log-log plot per strategy and sweep (fig3_<strategy>_<sweep>.png) and the
// floor leaves of the finest solutions.
// Run: target/release/penumbra run scripts/paper/fig3_convergence.rhai [variant]
import "common" as c;

// (Rhai functions cannot see script constants: these are repeated as
// literals in exact() below.)
const PI = 3.141592653589793;
const N = 60;              // grid resolution
const OCC_Y = 0.3;
const SRC_Y = 1.0;
const RHO = 0.5;

// ---- the exact reference ----------------------------------------------

/// Form factor from the point (px, 0, pz) with normal +y to the polygon
/// `poly` (array of [x, z]) in the plane y = h.
fn ff_polygon(px, pz, h, poly) {
    let n = poly.len();
    if n < 3 { return 0.0; }
    let sum = 0.0;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let ax = a[0] - px; let ay = h; let az = a[1] - pz;
        let bx = b[0] - px; let by = h; let bz = b[1] - pz;
        // c = a × b; contribution = angle(a, b) * c_y / |c|
        let cx = ay * bz - az * by;
        let cy = az * bx - ax * bz;
        let cz = ax * by - ay * bx;
        let cl = (cx * cx + cy * cy + cz * cz).sqrt();
        if cl < 1e-300 { continue; }
        let la = (ax * ax + ay * ay + az * az).sqrt();
        let lb = (bx * bx + by * by + bz * bz).sqrt();
        let cosg = (ax * bx + ay * by + az * bz) / (la * lb);
        // min/max, not `if cosg > 1.0`: Rhai compares floats with a
        // relative tolerance of f64::EPSILON, so 1.0000000000000002 > 1.0
        // is false there, and acos of it is NaN.
        cosg = cosg.min(1.0).max(-1.0);
        sum += cosg.acos() * cy / cl;
    }
    (sum / (2.0 * 3.141592653589793)).abs()
}

/// Howell: a point below one corner of a parallel |a| × |b| rectangle at
/// height c, signed by the signs of a and b.
fn corner(a, b, c) {
    if a == 0.0 || b == 0.0 { return 0.0; }
    let sign = if (a < 0.0) != (b < 0.0) { -1.0 } else { 1.0 };
    let x = a.abs() / c;
    let y = b.abs() / c;
    let sx = (1.0 + x * x).sqrt();
    let sy = (1.0 + y * y).sqrt();
    sign * (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * 3.141592653589793)
}

/// Cross product sign of (b - a) × (p - a) in the xz plane.
fn side(a, b, p) { (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) }

/// Sutherland–Hodgman: `subject` clipped by the convex `clip` (both
/// counter-clockwise in (x, z) with positive `side`).
fn clip_convex(subject, clip) {
    let out = subject;
    let m = clip.len();
    for i in 0..m {
        if out.len() == 0 { break; }
        let a = clip[i];
        let b = clip[(i + 1) % m];
        let inp = out;
        out = [];
        let k = inp.len();
        for j in 0..k {
            let p = inp[j];
            let q = inp[(j + 1) % k];
            let sp = side(a, b, p);
            let sq = side(a, b, q);
            if sp >= 0.0 { out.push(p); }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                out.push([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]);
            }
        }
    }
    out
}

/// Makes a polygon (array of [x, z]) positively oriented for `side`.
fn ccw(poly) {
    let a = 0.0;
    let n = poly.len();
    for i in 0..n { let p = poly[i]; let q = poly[(i + 1) % n]; a += p[0] * q[1] - q[0] * p[1]; }
    if a < 0.0 { poly.reverse(); }
    poly
}

// ---- the scene -------------------------------------------------------

let variant = if ARGS.len() > 0 { ARGS[0] } else { "pyramid" };
if !["pyramid", "floating", "wall"].contains(variant) { throw `fig3: ARGS[0] must be "pyramid", "floating" or "wall", got ${variant}`; }
let dir = if variant == "pyramid" { "paper/fig3/" } else { `paper/fig3_${variant}/` };

let s = scene();
let black = material(#{ reflectance: [0.0, 0.0, 0.0] });
let floor_mat = material(#{ reflectance: [RHO, RHO, RHO] });
// The exact model: `sources` (each #{ pts: [[x, z]...] ccw, h, e }) and
// the occluder `occ` (#{ kind, pts (xz), h, apex }).
let sources = [];
let occ = #{ kind: variant, pts: [], h: 0.0, apex: [0.0, 0.0] };   // apex (x, z)
let floor = ();
let lights = [];
let extent = 0.0;    // floor side
let origin = 0.0;    // floor corner (x = z = origin)
if variant == "pyramid" {
    extent = 6.0; origin = -3.0;
    floor = s.add_quad([-3.0, 0.0, -3.0], [0.0, 0.0, 6.0], [6.0, 0.0, 0.0], floor_mat);
    let turn = 25.0 * PI / 180.0;
    let base = [];
    for k in 0..4 {
        let t = turn + k * PI / 2.0 + PI / 4.0;
        occ.pts.push([2.0.sqrt() * t.cos(), 2.0.sqrt() * t.sin()]);
    }
    occ.pts = ccw(occ.pts);
    for q in occ.pts { base.push([q[0], 0.0, q[1]]); }
    occ.h = 2.5;
    // add_pyramid wants the base counter-clockwise seen from the apex
    // (above), the reverse of `occ.pts`' order in (x, z); the other way
    // round the pyramid is inside out and its base, facing up, lies on
    // the floor as a coincident pair.
    let up = base;
    up.reverse();
    s.add_pyramid(up, [0.0, 2.5, 0.0], black);
    for cxz in [[-1.5, -0.5], [1.2, 0.8]] {
        let cx = cxz[0]; let cz = cxz[1];
        let tri = [[cx - 0.3, cz - 0.25], [cx + 0.3, cz - 0.25], [cx, cz + 0.35]];
        // In this order the counter-clockwise rule makes the front face down.
        let pts = [];
        for q in tri { pts.push([q[0], 4.0, q[1]]); }
        let id = s.add_polygon(pts, material(#{ emission: [1.0, 1.0, 1.0] }));
        lights.push(id);
        sources.push(#{ pts: ccw(tri), h: 4.0, e: 1.0 });
    }
} else {
    extent = 2.0; origin = 0.0;
    floor = s.add_quad([0.0, 0.0, 0.0], [0.0, 0.0, 2.0], [2.0, 0.0, 0.0], floor_mat);
    lights.push(s.add_quad([0.5, SRC_Y, 0.5], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], material(#{ emission: [1.0, 1.0, 1.0] })));
    sources.push(#{ pts: ccw([[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]]), h: SRC_Y, e: 1.0 });
    let ang = 30.0 * PI / 180.0;
    if variant == "floating" {
        for k in 0..4 {
            let t = ang + k * PI / 2.0 + PI / 4.0;
            occ.pts.push([1.0 + 0.3 * 2.0.sqrt() * t.cos(), 1.05 + 0.3 * 2.0.sqrt() * t.sin()]);
        }
        occ.pts = ccw(occ.pts);
        occ.h = OCC_Y;
        let pts = [];
        for q in occ.pts { pts.push([q[0], OCC_Y, q[1]]); }
        s.add_polygon(pts, black);       // facing is irrelevant to blocking
    } else {
        let c = [1.0, 1.1];
        let u = [0.4 * ang.cos(), 0.4 * ang.sin()];
        occ.pts = [[c[0] - u[0], c[1] - u[1]], [c[0] + u[0], c[1] + u[1]]];
        occ.h = 0.4;
        let a = occ.pts[0]; let b = occ.pts[1];
        s.add_polygon([[a[0], 0.0, a[1]], [b[0], 0.0, b[1]], [b[0], 0.4, b[1]], [a[0], 0.4, a[1]]], black);
    }
}

/// Convex hull (counter-clockwise for `side`) of points [x, z]: Andrew's
/// monotone chain.
fn hull(points) {
    let p = points;
    p.sort(|a, b| if a[0] < b[0] || (a[0] == b[0] && a[1] < b[1]) { -1 } else if a[0] == b[0] && a[1] == b[1] { 0 } else { 1 });
    if p.len() < 3 { return p; }
    let lower = [];
    for q in p {
        while lower.len() >= 2 && side(lower[lower.len() - 2], lower[lower.len() - 1], q) <= 0.0 { lower.pop(); }
        lower.push(q);
    }
    let upper = [];
    let r = p; r.reverse();
    for q in r {
        while upper.len() >= 2 && side(upper[upper.len() - 2], upper[upper.len() - 1], q) <= 0.0 { upper.pop(); }
        upper.push(q);
    }
    lower.pop(); upper.pop();
    lower + upper
}

/// Point-in-convex-polygon (ccw) in the xz plane.
fn inside(p, poly) {
    let n = poly.len();
    for i in 0..n { if side(poly[i], poly[(i + 1) % n], p) < 0.0 { return false; } }
    true
}

/// The occluder's shadow seen from floor point (x, 0, z) on the plane at
/// height h (a convex polygon [x, z], possibly empty).
fn shadow(x, z, h, occ) {
    let proj = [];
    if occ.kind == "pyramid" {
        // Apex projected from the point, swept along the (horizontal)
        // directions to the base corners: truncated 1e4 m out.
        let t = h / occ.h;
        let a = [x + (occ.apex[0] - x) * t, z + (occ.apex[1] - z) * t];
        proj.push(a);
        for v in occ.pts { proj.push([a[0] + (v[0] - x) * 1e4, a[1] + (v[1] - z) * 1e4]); }
        return hull(proj);
    }
    let scale = h / occ.h;
    if occ.kind == "floating" {
        for v in occ.pts { proj.push([x + (v[0] - x) * scale, z + (v[1] - z) * scale]); }
    } else {
        // The wall: between the rays from the point through its two feet,
        // beyond its top edge (truncated 1e3 m out, far past the source).
        let a = occ.pts[0]; let b = occ.pts[1];
        let far = scale + 1e3;
        proj = [[x + (a[0] - x) * scale, z + (a[1] - z) * scale], [x + (b[0] - x) * scale, z + (b[1] - z) * scale],
                [x + (b[0] - x) * far, z + (b[1] - z) * far], [x + (a[0] - x) * far, z + (a[1] - z) * far]];
    }
    ccw(proj)
}

/// Exact radiosity at floor point (x, 0, z).
fn exact(x, z, sources, occ) {
    if occ.kind == "pyramid" && inside([x, z], occ.pts) { return 0.0; }
    let b = 0.0;
    for src in sources {
        let f = ff_polygon(x, z, src.h, src.pts);
        let hidden = clip_convex(src.pts, shadow(x, z, src.h, occ));
        b += 0.5 * src.e * (f - ff_polygon(x, z, src.h, hidden));
    }
    b
}

// Self-check of the contour formula against Howell (unoccluded source).
for p in [[1.0, 1.0], [0.2, 1.7], [1.9, 0.1]] {
    let x = p[0]; let z = p[1];
    let howell = corner(1.5 - x, 1.5 - z, 1.0) - corner(0.5 - x, 1.5 - z, 1.0)
               - corner(1.5 - x, 0.5 - z, 1.0) + corner(0.5 - x, 0.5 - z, 1.0);
    let contour = ff_polygon(x, z, SRC_Y, ccw([[0.5, 0.5], [1.5, 0.5], [1.5, 1.5], [0.5, 1.5]]));
    if (howell - contour).abs() > 1e-9 { throw `contour formula ${contour} vs Howell ${howell} at ${p}`; }
}

let pts = [];
let ref = [];
let bmax = 0.0;
for i in 0..N {
    for j in 0..N {
        let x = origin + extent * (i + 0.5) / N;
        let z = origin + extent * (j + 0.5) / N;
        let b = exact(x, z, sources, occ);
        pts.push([x, 0.0, z]);
        ref.push(b);
        if b > bmax { bmax = b; }
    }
}
let bad = ref.filter(|b| b.is_nan() || b.is_infinite() || b < 0.0);
if bad.len() > 0 { throw `fig3: ${bad.len()} reference values are not finite`; }
print(`scene: ${variant}; reference: ${N}×${N} points, max B = ${bmax}, umbra min = ${ref.reduce(|a, b| if b < a { b } else { a }, 1e9)}`);

// ---- the sweep ---------------------------------------------------------

let tolerances = [1.0, 0.5, 0.25, 0.12, 0.06, 0.03, 0.015];
let d = discontinuities(s, #{ sources: lights });
print(`discontinuity segments on the floor: ${d.segments(floor).len()} (D0 ${d.count("D0")}, D1 ${d.count("D1")}, D2 ${d.count("D2")})`);
let rows = [];
print("");
print("Figure 3 (paper: log-log curves only; discontinuity-driven converges faster, regular max error stalls)");
print("subdivision   | sweep | tolerance | min_area | floor elements | RMS error | max error | seconds");
// Two sweeps per strategy: (1) the tolerance (adaptive refinement, min_area
// 1e-6), (2) the level, as in fig4: tolerance 1e-4 (refine everything)
// and min_area = 1.5 × 4 / 2^k, k = 4..10 (uniform refinement; k = 12 takes 80 s per strategy).
let settings = [];
for tol in tolerances { settings.push(#{ sweep: "tolerance", tolerance: tol, min_area: 1e-6 }); }
for k in [4, 6, 8, 10] { settings.push(#{ sweep: "level", tolerance: 1e-4, min_area: 1.5 * extent * extent / (2.0 ** k), level: k }); }
let series = #{};
for sub in ["discontinuity", "regular"] {
    for sw in ["tolerance", "level"] { series[`${sub}_${sw}`] = #{ n: [], rms: [], max: [] }; }
    for st in settings {
        let tol = st.tolerance;
        let opts = #{ subdivision: sub, tolerance: tol, min_area: st.min_area };
        if sub == "discontinuity" { opts.discontinuities = d; } else { opts.discontinuities = "none"; }
        let g = global_pass(s, opts);
        let n = g.leaves(floor).len();
        let se = 0.0;
        let mx = 0.0;
        for k in 0..pts.len() {
            let e = (g.radiosity(floor, pts[k])[0] - ref[k]).abs() / bmax;
            se += e * e;
            if e > mx { mx = e; }
        }
        let rms = (se / pts.len()).sqrt();
        print(`${sub}${if sub == "regular" { "      " } else { "" }} | ${st.sweep} | ${tol} | ${c::fmt(st.min_area, 6)} | ${n} | ${c::fmt(rms, 5)} | ${c::fmt(mx, 4)} | ${c::fmt(g.stats().seconds.total, 3)}`);
        rows.push([sub, st.sweep, tol, st.min_area, n, rms, mx, g.stats().seconds.total]);
        let key = `${sub}_${st.sweep}`;
        series[key].n.push(n);
        series[key].rms.push(rms);
        series[key].max.push(mx);
        if st.sweep == "tolerance" && tol == tolerances[tolerances.len() - 1] {
            let mid = origin + 0.5 * extent;
            let top = if variant == "pyramid" {
                camera(#{ eye: [mid, 3.5, mid], target: [mid, 0.0, mid], up: [0.0, 0.0, -1.0], fov: 81.2, width: 256, height: 256 })
            } else {
                camera(#{ eye: [mid, 0.25, mid], target: [mid, 0.0, mid], up: [0.0, 0.0, -1.0], fov: 151.9, width: 256, height: 256 })
            };
            g.render(top, #{ samples: 2, overlay: "leaves" }).save(out_path(`${dir}leaves_${sub}.png`));
        }
    }
}
write_csv(out_path(dir + "fig3.csv"), ["subdivision", "sweep", "tolerance", "min_area", "floor_elements", "rms_error", "max_error", "seconds"], rows);

// Log-log slopes (least squares over the sweep).
fn slope(xs, ys) {
    let n = xs.len();
    let sx = 0.0; let sy = 0.0; let sxx = 0.0; let sxy = 0.0;
    for i in 0..n { let x = xs[i].to_float().ln(); let y = ys[i].ln(); sx += x; sy += y; sxx += x * x; sxy += x * y; }
    (n * sxy - sx * sy) / (n * sxx - sx * sx)
}
for key in series.keys() {
    let v = series[key];
    print(`${key}: log-log slope RMS ${c::fmt(slope(v.n, v.rms), 2)}, max ${c::fmt(slope(v.n, v.max), 2)}`);
}

// plot() takes one x array for all series, and the strategies reach
// different element counts: one plot per strategy, sweep and metric.
for key in series.keys() {
    let v = series[key];
    let p = plot(#{ x: v.n, y: [v.rms, v.max], labels: ["RMS error", "max error"],
                    log_x: true, log_y: true, title: `Fig. 3 (${variant}): ${key}`,
                    x_label: "floor elements", y_label: "error / max B" });
    p.save(out_path(`${dir}fig3_${key}.png`));
}
print(`wrote ${out_path(dir)}`);
