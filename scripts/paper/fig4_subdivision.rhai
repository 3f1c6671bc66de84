// Paper Figure 4: discontinuity-driven vs regular subdivision of the floor
// of pyramid_floor (taller pyramid, common.rhai) (a pyramid under two small triangular sources), at
// subdivision levels 2, 4, 6, 8.
//
// How a "level" is reached: the API has no depth cap, so every link is
// forced to refine (tolerance 1e-4, far below any link's error) and the
// minimum node area stops it: a leaf splits only while its area is at least
// min_area, so min_area = 1.5 × A / 2^k (A = 100 m², the floor) stops a
// regular (equal-area halving) tree exactly at depth k, 2^k leaves on the
// floor. Discontinuity splits give unequal children, so for the
// discontinuity-driven tree the same min_area means "elements about as large
// as level k's": its leaves may sit a level above or below k. Both trees'
// floor leaf counts and average depths are printed.
//
// Writes out/paper/fig4/: a1 (3D view), a2 (radiance on the floor, local
// pass method D), a3 (discontinuities on the floor), b1..b4 (discontinuity
// subdivision, levels 2/4/6/8), c1..c4 (regular), and fig4.csv.
// Run: target/release/penumbra run scripts/paper/fig4_subdivision.rhai
import "common" as c;

// The library pyramid_floor hides its shadows under the pyramid (see
// common.rhai); this is the same scene with the apex at 2.5 m.
let s = c::pyramid_floor_tall();
let floor = 0;
let area = s.polygon(floor).area;
let dir = "paper/fig4/";

// Looking straight down from below the sources (y = 3.5): the floor (10 × 10)
// fills a square image exactly.
let top = camera(#{ eye: [0.0, 3.5, 0.0], target: [0.0, 0.0, 0.0], up: [0.0, 0.0, -1.0],
                    fov: 110.0, width: 256, height: 256 });
let view = camera(#{ eye: [6.5, 6.0, 8.0], target: [0.0, 0.3, 0.0], fov: 55.0, width: 320, height: 240 });

// Row a: the scene, the floor's radiance, the discontinuities on it.
let d = discontinuities(s, #{ sources: "emitters" });
let ref_g = global_pass(s, #{ accuracy: "medium", discontinuities: d });
let ref_m = local_pass(ref_g, #{ method: "D" });
ref_m.render(view, #{ samples: 2 }).save(out_path(dir + "a1_view.png"));
ref_m.polygon_image(floor, #{ width: 256, height: 256, overlay: false }).save(out_path(dir + "a2_floor_radiance.png"));
ref_m.polygon_image(floor, #{ width: 256, height: 256, overlay: "discontinuities" }).save(out_path(dir + "a3_floor_discontinuities.png"));
print(`discontinuity segments: ${d.count()} (D0 ${d.count("D0")}, D1 ${d.count("D1")}, D2 ${d.count("D2")}); on the floor ${d.segments(floor).len()}`);

let rows = [];
print("");
print("Figure 4 (paper: images only; level k = up to 2^k floor leaves)");
print("level | subdivision   | floor leaves | all leaves | nodes | avg depth | seconds");
let col = 0;
for k in [2, 4, 6, 8] {
    col += 1;
    for sub in ["discontinuity", "regular"] {
        let opts = #{ subdivision: sub, tolerance: 1e-4, min_area: 1.5 * area / (2.0 ** k) };
        if sub == "discontinuity" { opts.discontinuities = d; }
        let g = global_pass(s, opts);
        let st = g.stats();
        let n = g.leaves(floor).len();
        let row = if sub == "discontinuity" { "b" } else { "c" };
        g.render(top, #{ samples: 2, overlay: "leaves" }).save(out_path(`${dir}${row}${col}_${sub}_level${k}.png`));
        print(`${k}     | ${sub}${if sub == "regular" { "      " } else { "" }} | ${n} | ${st.leaf_nodes} | ${st.total_nodes} | ${st.average_depth} | ${st.seconds.total}`);
        rows.push([k, sub, n, 2 ** k, st.leaf_nodes, st.total_nodes, st.average_depth, st.seconds.total]);
    }
}
write_csv(out_path(dir + "fig4.csv"),
          ["level", "subdivision", "floor_leaves", "regular_floor_leaves_2^k", "leaf_nodes", "total_nodes", "average_depth", "seconds"], rows);
print(`wrote ${out_path(dir)}`);
