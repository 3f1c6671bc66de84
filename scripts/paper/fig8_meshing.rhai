// Paper Figure 8 and Table 2: the exhibit room's floor meshed with no
// discontinuities, D0 only, and D0 + D1 + D2, from the medium global
// solution; mesh overlay (top row) and shaded floor (bottom row).
//
// ARGS: the shading method (default B). The paper used method D, and
// run_all.sh passes D (about 2 s for the three meshes).
// Plain CDT (min_angle: 0) as in the paper.
// Writes out/paper/fig8/: a<i>_mesh_<set>.png, b<i>_floor_<set>.png, table2.csv.
// Run: target/release/penumbra run scripts/paper/fig8_meshing.rhai
import "scenes" as scenes;
import "common" as c;

let method = if ARGS.len() > 0 { ARGS[0] } else { "B" };
let dir = "paper/fig8/";
let s = scenes::exhibit_room();
// The floor: the upward-facing polygon at y = 0 (the library room lists
// the x walls first; the floor is id 2).
let floor = -1;
for i in 0..s.polygon_count() {
    let p = s.polygon(i);
    if p.normal[1] > 0.99 && p.centroid[1].abs() < 1e-9 && p.area > 30.0 { floor = i; }
}
let d = discontinuities(s, #{ sources: "emitters" });
let g = global_pass(s, #{ accuracy: "medium", discontinuities: d });

// Paper Table 2 (HP 9000/720 seconds; "0:39" read as 0.39 s).
let paper = #{ none: [0.39, 9, 0, 1170, 2739], d0: [0.39, 10, 36, 1190, 3027], all: [0.81, 26, 559, 2384, 5674] };
let rows = [];
print(`Table 2 (method ${method}; paper used D). columns: triangulation s, shading s, disc. segments, CDT elements, shading calls`);
print("mesh | paper | ours (whole scene) | ours floor triangles");
let i = 0;
for set in ["none", "d0", "all"] {
    i += 1;
    let m = local_pass(g, #{ method: method, discontinuities: set, min_angle: 0, adaptive: false });
    let st = m.stats();
    m.polygon_image(floor, #{ width: 256, height: 256, overlay: true }).save(out_path(`${dir}a${i}_mesh_${set}.png`));
    m.polygon_image(floor, #{ width: 256, height: 256, overlay: false }).save(out_path(`${dir}b${i}_floor_${set}.png`));
    let ft = m.triangles(floor).len();
    let o = [st.seconds.triangulation, st.seconds.shading, st.discontinuity_segments, st.cdt_elements, st.shading_calls];
    print(`${set} | ${paper[set]} | [${c::fmt(o[0], 3)}, ${c::fmt(o[1], 3)}, ${o[2]}, ${o[3]}, ${o[4]}] | ${ft}`);
    rows.push([set, paper[set][0], o[0], paper[set][1], o[1], paper[set][2], o[2], paper[set][3], o[3], paper[set][4], o[4], ft]);
}
write_csv(out_path(dir + "table2.csv"),
          ["mesh", "paper_triangulation_s", "ours_triangulation_s", "paper_shading_s", "ours_shading_s",
           "paper_disc_segments", "ours_disc_segments", "paper_cdt_elements", "ours_cdt_elements",
           "paper_shading_calls", "ours_shading_calls", "ours_floor_triangles"], rows);
print(`wrote ${out_path(dir)}`);
