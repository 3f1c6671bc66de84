// Paper Figures 6 and 7 and Table 1: the exhibit room, low / medium / high
// global solutions (Fig. 6 top: the leaves; bottom: the local meshes), and
// each fed to the local pass with methods A, B, C, D (Fig. 7: twelve
// images), with Table 1's statistics beside the paper's.
//
// ARGS: the methods to run (default A B C D), e.g.
//   target/release/penumbra run scripts/paper/fig6_fig7_exhibit.rhai A B
// The local mesh is the plain CDT of leaf corners, boundaries and
// discontinuities (min_angle: 0, as in the paper; the library default adds
// Delaunay refinement to 20°, about 10× the elements).
// Writes out/paper/fig6_fig7/: fig6_<acc>_leaves.png, fig6_<acc>_mesh.png,
// fig7_<method><col>.png (240 × 180), table1.csv.
import "scenes" as scenes;
import "common" as c;

let methods = if ARGS.len() > 0 { ARGS } else { ["A", "B", "C", "D"] };
let dir = "paper/fig6_fig7/";
let s = scenes::exhibit_room();
let cam = camera(#{ eye: [0.4, 2.6, 5.6], target: [3.0, 0.9, 3.0], fov: 75.0, width: 240, height: 180 });

// Table 1 of the paper (HP 9000/720, seconds; "0:53" read as 0.53 s).
let paper = #{
    input_polygons: [47, 47, 47], disc_segments: [559, 559, 559], initial_links: [652, 652, 652],
    total_links: [720, 1316, 21805], total_nodes: [147, 803, 6041], leaf_nodes: [97, 425, 3044],
    cdt_elements: [1538, 2384, 8177], shading_calls: [3799, 5674, 17984],
    s_initial_linking: [6, 6, 6], s_discontinuities: [1, 1, 1], s_hierarchical: [1, 4, 60],
    s_triangulation: [0.53, 0.81, 2.78],
    s_method_A: [1, 2, 13], s_method_B: [6, 10, 80], s_method_C: [405, 624, 2633], s_method_D: [20, 26, 110]
};
let ours = #{};
for k in paper.keys() { ours[k] = []; }

let d = discontinuities(s, #{ sources: "emitters" });
let accs = ["low", "medium", "high"];
for col in 0..3 {
    let acc = accs[col];
    let g = global_pass(s, #{ accuracy: acc, discontinuities: d });
    let gs = g.stats();
    g.render(cam, #{ samples: 2, overlay: "leaves" }).save(out_path(`${dir}fig6_${acc}_leaves.png`));
    ours.input_polygons.push(gs.input_polygons);
    ours.disc_segments.push(gs.discontinuity_segments);
    ours.initial_links.push(gs.initial_links);
    ours.total_links.push(gs.total_links);
    ours.total_nodes.push(gs.total_nodes);
    ours.leaf_nodes.push(gs.leaf_nodes);
    ours.s_initial_linking.push(gs.seconds.linking);
    ours.s_discontinuities.push(gs.seconds.discontinuities);
    ours.s_hierarchical.push(gs.seconds.setup + gs.seconds.refine + gs.seconds.solve);
    let first = true;
    for meth in ["A", "B", "C", "D"] {
        if !methods.contains(meth) { ours[`s_method_${meth}`].push("-"); continue; }
        let m = local_pass(g, #{ method: meth, min_angle: 0, adaptive: false });
        let ms = m.stats();
        if first {
            ours.cdt_elements.push(ms.cdt_elements);
            ours.shading_calls.push(ms.shading_calls);
            ours.s_triangulation.push(ms.seconds.triangulation);
            m.render(cam, #{ samples: 1, overlay: "mesh" }).save(out_path(`${dir}fig6_${acc}_mesh.png`));
            first = false;
        }
        ours[`s_method_${meth}`].push(ms.seconds.shading);
        m.render(cam, #{ samples: 2 }).save(out_path(`${dir}fig7_${meth}${col + 1}.png`));
        print(`${acc} ${meth}: ${ms.cdt_elements} elements, ${ms.shading_calls} shading calls, ${c::fmt(ms.seconds.shading, 3)} s shading`);
    }
    if first { ours.cdt_elements.push("-"); ours.shading_calls.push("-"); ours.s_triangulation.push("-"); }
}

let order = ["input_polygons", "disc_segments", "initial_links", "total_links", "total_nodes", "leaf_nodes",
             "cdt_elements", "shading_calls", "s_initial_linking", "s_discontinuities", "s_hierarchical",
             "s_triangulation", "s_method_A", "s_method_B", "s_method_C", "s_method_D"];
let rows = [];
print("");
print("Table 1 (paper = HP 9000/720 seconds; ours = this machine, seconds)");
print("row | paper low | ours low | paper medium | ours medium | paper high | ours high");
for k in order {
    let row = [k];
    let line = k;
    for i in 0..3 {
        let o = ours[k][i];
        let of = if type_of(o) == "f64" { c::fmt(o, 3) } else { `${o}` };
        row.push(paper[k][i]); row.push(o);
        line += ` | ${paper[k][i]} | ${of}`;
    }
    rows.push(row);
    print(line);
}
write_csv(out_path(dir + "table1.csv"),
          ["statistic", "paper_low", "ours_low", "paper_medium", "ours_medium", "paper_high", "ours_high"], rows);
print(`wrote ${out_path(dir)}`);
