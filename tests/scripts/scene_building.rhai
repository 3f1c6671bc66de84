// Scene builders, ids, queries and the shared-handle semantics.
import "testing" as t;

let grey = material(#{ reflectance: [0.5, 0.5, 0.5] });
let lamp = material(#{ emission: [10.0, 10.0, 10.0] });
t::assert_all_near(grey.emission, [0.0, 0.0, 0.0], 0.0, "missing keys are 0");

let s = scene();
t::assert_eq(s.polygon_count(), 0, "empty scene");

let room = s.add_room(vec3(0, 0, 0), vec3(4, 3, 5), grey);
// Rooms list floor, ceiling, then walls; the ids are the first six.
let sorted = room; sorted.sort();
t::assert_eq(sorted, [0, 1, 2, 3, 4, 5], "room ids are 0..5");
t::assert_all_near(s.polygon(room[0]).normal, [0.0, 1.0, 0.0], 1e-12, "floor faces up");
t::assert_all_near(s.polygon(room[1]).normal, [0.0, -1.0, 0.0], 1e-12, "ceiling faces down");

let q = s.add_quad([1, 2.9, 1], [1, 0, 0], [0, 0, 1], lamp);
t::assert_eq(q, 6, "quad id");
t::assert_all_near(s.polygon(q).normal, [0.0, -1.0, 0.0], 1e-12, "front = u x v");
t::assert_near(s.polygon(q).area, 1.0, 1e-12, "quad area");

let b = s.add_box([1, 0, 1], [2, 1, 3], grey);
t::assert_eq(b.len(), 6, "box faces");
let info = s.polygon(b[0]);
t::assert_all_near(info.normal, [-1.0, 0.0, 0.0], 1e-12, "box -x face points outward");
t::assert_near(info.area, 2.0, 1e-12, "box -x face area");

let tri = s.add_polygon([vec3(3, 0.5, 3), [3.5, 0.5, 3], [3, 0.5, 3.5]], grey);
t::assert_eq(tri, 13, "polygon id");

t::assert_eq(s.polygon_count(), 14, "count");
t::assert_eq(s.emitters(), [6], "emitters");

let bb = s.bounds();
t::assert_all_near(bb.min, [0.0, 0.0, 0.0], 1e-12, "bounds min");
t::assert_all_near(bb.max, [4.0, 3.0, 5.0], 1e-12, "bounds max");
t::assert_near(bb.size, sqrt(16.0 + 9.0 + 25.0), 1e-12, "bounds diagonal");

// An L-shaped face is split into convex pieces with consecutive ids and a warning.
let before = s.polygon_count();
let pieces = s.add_face([[0, 0.1, 0], [2, 0.1, 0], [2, 0.1, 1], [1, 0.1, 1], [1, 0.1, 2], [0, 0.1, 2]], grey);
t::assert_true(pieces.len() >= 2, "L split");
t::assert_eq(pieces[0], before, "first piece keeps the first id");
t::assert_eq(s.diagnostics().len(), 1, "one warning");
t::assert_true(s.diagnostics()[0].message.contains("convex"), "warning says why");

// Prisms and pyramids.
let p = scene();
let base = [[0, 0, 0], [0, 0, 1], [1, 0, 0]];
t::assert_eq(p.add_prism(base, 2.0, grey).len(), 5, "prism faces");
t::assert_eq(p.add_pyramid(base, [0.3, 1, 0.3], grey).len(), 4, "pyramid faces");

// Scenes are shared handles: another name, a function argument, the same scene.
fn add_floor_tile(sc, m) { sc.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], m) }
let alias = p;
add_floor_tile(alias, grey);
t::assert_eq(p.polygon_count(), 10, "mutation through an alias and a function");

// add_scene copies polygons.
let merged = scene();
merged.add_scene(p);
merged.add_scene(p);
t::assert_eq(merged.polygon_count(), 20, "add_scene");

// set_material turns a polygon into an emitter.
merged.set_material(0, emitter([1, 2, 3]));
t::assert_eq(merged.emitters(), [0], "set_material");
t::assert_all_near(merged.polygon(0).emission, [1.0, 2.0, 3.0], 0.0, "emission kept");

// Library errors are catchable with the library's message.
let caught = "";
try { s.add_polygon([[0, 0, 0], [1, 0, 0], [2, 0, 0]], grey); } catch (e) { caught = e; }
t::assert_true(caught.contains("degenerate"), `degenerate polygon error: ${caught}`);
caught = "";
try { material(#{ reflectance: [1.0, 0.5, 0.5] }); } catch (e) { caught = e; }
t::assert_true(caught.contains("reflectance"), `reflectance range error: ${caught}`);
caught = "";
try { s.polygon(1000); } catch (e) { caught = e; }
t::assert_true(caught.contains("no polygon 1000"), `bad id error: ${caught}`);

// A builder that fails adds none of its faces: this prism's base and top
// and three sides are fine, its fourth side (a repeated base point) is not.
let before = s.polygon_count();
caught = "";
try {
    s.add_prism([[0, 0, 0], [2, 0, 0], [1, 0, 0.5], [1, 0, 2], [1, 0, 2]], -1.0, grey);
} catch (e) { caught = e; }
t::assert_true(caught.contains("at least 3 distinct vertices"), `prism error: ${caught}`);
t::assert_eq(s.polygon_count(), before, "a failed add_prism leaves the scene as it was");
