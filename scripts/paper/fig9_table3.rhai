// Paper Figure 9 and Table 3: the furnished gallery (~1,700 polygons, sun
// through a window and a ceiling light). HDMR: discontinuity-driven
// subdivision, every discontinuity in both passes, shading method D (ARGS[0]
// overrides, see below). HR emulation: regular subdivision, no
// discontinuities in either pass, method A (the leaves' values
// interpolated; the paper also drew it with linear interpolation, penumbra
// always uses its quadratic elements).
//
// ARGS: [hdmr_method] (default D), e.g. `... fig9_table3.rhai B`.
// Medium accuracy, plain CDT (min_angle: 0), 320 × 240 images.
// Writes out/paper/fig9/: hdmr.png, hr.png, hdmr_mesh.png, hr_mesh.png, table3.csv.
// Run: target/release/penumbra run scripts/paper/fig9_table3.rhai
import "scenes" as scenes;
import "common" as c;

let hdmr_method = if ARGS.len() > 0 { ARGS[0] } else { "D" };
let dir = "paper/fig9/";
let s = scenes::gallery();
let cam = camera(#{ eye: [12.5, 2.6, 11.0], target: [6.0, 0.8, 3.0], fov: 75.0, width: 320, height: 240 });

let runs = [
    #{ name: "HDMR", g: #{ accuracy: "medium", subdivision: "discontinuity", discontinuities: "all" },
       l: #{ method: hdmr_method, discontinuities: "all", min_angle: 0, adaptive: false } },
    #{ name: "HR", g: #{ accuracy: "medium", subdivision: "regular", discontinuities: "none" },
       l: #{ method: "A", discontinuities: "none", min_angle: 0, adaptive: false } },
];
// Paper Table 3 (HP 9000/720; times in seconds).
let paper = #{
    HDMR: #{ initial_linking: 8187, discontinuities: 546, hierarchical: 1002, triangulation: 21, shading: 2029, total: 11816,
             input_polygons: 1688, disc_segments: 18664, initial_links: 165814, links_after_culling: 27002,
             total_links: 39056, total_nodes: 5778, leaf_nodes: 3733, average_depth: 1.31,
             cdt_elements: 41090, shading_calls: 109885, recomputed_form_factors: 3609941, recomputed_visibility: 128705 },
    HR: #{ initial_linking: 8187, discontinuities: 0, hierarchical: 14281, triangulation: 16, shading: 51, total: 22535,
           input_polygons: 1688, disc_segments: 0, initial_links: 165814, links_after_culling: 27002,
           total_links: 161668, total_nodes: 35454, leaf_nodes: 18571, average_depth: 2.04,
           cdt_elements: 41284, shading_calls: 101208, recomputed_form_factors: 0, recomputed_visibility: 0 }
};
let ours = #{};
for r in runs {
    let t0 = timestamp();
    let g = global_pass(s, r.g);
    let gs = g.stats();
    print(`${r.name}: global pass ${c::fmt(gs.seconds.total, 2)} s, ${gs.leaf_nodes} leaves`);
    let m = local_pass(g, r.l);
    let ms = m.stats();
    print(`${r.name}: local pass (method ${r.l.method}) ${c::fmt(ms.seconds.total, 2)} s, ${ms.cdt_elements} elements`);
    let name = r.name.to_lower();
    m.render(cam, #{ samples: 2 }).save(out_path(`${dir}${name}.png`));
    m.render(cam, #{ samples: 1, overlay: "mesh" }).save(out_path(`${dir}${name}_mesh.png`));
    ours[r.name] = #{
        initial_linking: gs.seconds.linking, discontinuities: gs.seconds.discontinuities,
        hierarchical: gs.seconds.setup + gs.seconds.refine + gs.seconds.solve,
        triangulation: ms.seconds.triangulation, shading: ms.seconds.shading, total: t0.elapsed,
        input_polygons: gs.input_polygons, disc_segments: gs.discontinuity_segments, initial_links: gs.initial_links,
        links_after_culling: gs.links_after_culling, total_links: gs.total_links, total_nodes: gs.total_nodes,
        leaf_nodes: gs.leaf_nodes, average_depth: gs.average_depth, cdt_elements: ms.cdt_elements,
        shading_calls: ms.shading_calls, recomputed_form_factors: ms.recomputed_form_factors,
        recomputed_visibility: ms.recomputed_visibility_terms };
}
let order = ["initial_linking", "discontinuities", "hierarchical", "triangulation", "shading", "total",
             "input_polygons", "disc_segments", "initial_links", "links_after_culling", "total_links",
             "total_nodes", "leaf_nodes", "average_depth", "cdt_elements", "shading_calls",
             "recomputed_form_factors", "recomputed_visibility"];
print("");
print(`Table 3 (times: paper HP 9000/720 seconds, ours seconds on this machine; HDMR method ${hdmr_method})`);
print("row | paper HDMR | ours HDMR | paper HR | ours HR");
let rows = [];
for k in order {
    let f = |x| if type_of(x) == "f64" { c::fmt(x, 3) } else { `${x}` };
    print(`${k} | ${paper.HDMR[k]} | ${f.call(ours.HDMR[k])} | ${paper.HR[k]} | ${f.call(ours.HR[k])}`);
    rows.push([k, paper.HDMR[k], ours.HDMR[k], paper.HR[k], ours.HR[k]]);
}
write_csv(out_path(dir + "table3.csv"), ["statistic", "paper_HDMR", "ours_HDMR", "paper_HR", "ours_HR"], rows);
print(`wrote ${out_path(dir)}`);
