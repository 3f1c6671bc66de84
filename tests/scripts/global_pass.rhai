// The global pass binding: shapes of the results, option errors, and the
// parallel-squares reference: two unit squares one unit apart, F = 0.19982
// (Howell C-11), so the receiver (ρ = 0.5) averages B = 0.5 × 0.19982.
import "testing" as t;

fn error_of(f) {
    try { f.call(); } catch (e) { return e; }
    throw "expected an error";
}

let s = scene();
let floor = s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], material(#{ reflectance: [0.5, 0.5, 0.5] }));
let light = s.add_quad([0, 1, 0], [1, 0, 0], [0, 0, 1], material(#{ emission: [1, 1, 1] }));

let g = global_pass(s, #{ accuracy: "high", discontinuities: "none" });
let b = g.average_radiosity(floor);
t::assert_rel(b[0], 0.5 * 0.19982, 0.005, "parallel squares, average radiosity");
t::assert_rel(b[2], 0.5 * 0.19982, 0.005, "parallel squares, blue channel");
t::assert_all_near(g.average_radiosity(light), [1.0, 1.0, 1.0], 1e-12, "the emitter keeps its emission");

// Radiosity at a point: near the centre it exceeds the average (F peaks there).
let c = g.radiosity(floor, vec3(0.5, 0, 0.5));
t::assert_true(c[1] > b[1], `centre ${c[1]} above average ${b[1]}`);
t::assert_eq(c.len(), 3, "radiosity is [r,g,b]");

let leaves = g.leaves(floor);
t::assert_true(leaves.len() > 1, "the receiver is subdivided");
let area = 0.0;
for l in leaves {
    t::assert_true(l.outline.len() >= 3, "a leaf outline has 3+ points");
    t::assert_eq(l.radiosity.len(), 3, "leaf radiosity is [r,g,b]");
}

let st = g.stats();
for k in ["input_polygons", "discontinuity_segments", "initial_links", "links_after_culling",
          "total_links", "total_nodes", "leaf_nodes", "average_depth", "iterations",
          "seconds", "memory_bytes"] {
    t::assert_true(k in st, `stats has ${k}`);
}
t::assert_eq(st.input_polygons, 2, "input polygons");
t::assert_true(st.leaf_nodes >= leaves.len(), "leaf count");
t::assert_true(st.seconds.total >= 0.0, "seconds per stage");

// Regular subdivision and the default (discontinuities from the emitters).
let r = global_pass(s, #{ accuracy: "low", subdivision: "regular" });
t::assert_rel(r.average_radiosity(floor)[0], 0.5 * 0.19982, 0.02, "regular, low accuracy");
let d = global_pass(s);
t::assert_true(type_of(d.discontinuities()) == "DiscontinuitySet", "default locates discontinuities");

// Option and id errors.
let e = error_of(|| global_pass(s, #{ acuracy: "high" }));
t::assert_true(e.contains("unknown option `acuracy`") && e.contains("did you mean `accuracy`"), e);
t::assert_true(e.contains("`tolerance`") && e.contains("`max_links`"), e);
e = error_of(|| global_pass(s, #{ accuracy: "extreme" }));
t::assert_true(e.contains("\"low\", \"medium\", \"high\""), e);
e = error_of(|| global_pass(s, #{ discontinuities: "some" }));
t::assert_true(e.contains("\"none\", \"d0\", \"all\""), e);
e = error_of(|| global_pass(s, #{ tolerance: -1 }));
t::assert_true(e.contains("positive number for `tolerance`"), e);
e = error_of(|| g.average_radiosity(7));
t::assert_true(e.contains("no polygon 7") && e.contains("0..=1"), e);
e = error_of(|| g.radiosity(floor, vec3(5, 0, 5)));
t::assert_true(e.contains("not on polygon"), e);
e = error_of(|| global_pass(s, #{ max_nodes: 3, discontinuities: "none" }));
t::assert_true(e.contains("max_nodes"), e);
