// Coincident (z-fighting) polygons in scripts: `s.stats().coincident_pairs`
// counts them and `s.coincident_pairs()` lists them, with the overlap's area;
// the later of a pair lies on the earlier, which is dark beneath it.
// (The warning `global_pass` prints is checked from Rust, on stderr.)
import "testing" as t;

let grey = material(#{ reflectance: [0.5, 0.5, 0.5] });

// A 2 × 2 floor facing up, and a unit quad lying on it, also facing up,
// overlapping its corner quarter [1.5, 2] × [1.5, 2] (0.25 m²).
let s = scene();
let floor = s.add_quad([0, 0, 0], [0, 0, 2], [2, 0, 0], grey);
let tile = s.add_quad([1.5, 0, 1.5], [0, 0, 1], [1, 0, 0], grey);
t::assert_eq(s.stats().coincident_pairs, 1, "one coincident pair");
let pairs = s.coincident_pairs();
t::assert_eq(pairs.len(), 1, "one pair listed");
t::assert_eq(pairs[0].a, floor, "first of the pair");
t::assert_eq(pairs[0].b, tile, "second of the pair");
t::assert_near(pairs[0].overlap_area, 0.25, 1e-9, "overlap area");

// A box's faces never overlap one another: still one pair, same ids.
s.add_box([3, 0, 3], [4, 1, 4], grey);
t::assert_eq(s.stats().coincident_pairs, 1, "a box adds no pair");
t::assert_eq(s.coincident_pairs()[0].a, floor, "ids unchanged");

// Not coincident: a tile sharing only an edge, one facing the other way,
// one lifted 1 mm.
let apart = scene();
apart.add_quad([0, 0, 0], [0, 0, 2], [2, 0, 0], grey);
apart.add_quad([2, 0, 0], [0, 0, 1], [1, 0, 0], grey);
apart.add_quad([0.2, 0, 0.2], [1, 0, 0], [0, 0, 1], grey);
apart.add_quad([0.2, 0.001, 0.2], [0, 0, 1], [1, 0, 0], grey);
t::assert_eq(apart.stats().coincident_pairs, 0, "no coincident pair");
t::assert_eq(apart.coincident_pairs(), [], "nothing listed");

// A room with a rug-sized quad on its floor, the usual way to make one;
// pairs are sorted and counted however many there are.
let room = scene();
let r = room.add_room([0, 0, 0], [4, 3, 4], grey);
let rug = room.add_quad([1, 0, 1], [0, 0, 1], [1, 0, 0], grey);
let rug2 = room.add_quad([2.5, 0, 2.5], [0, 0, 1], [1, 0, 0], grey);
t::assert_eq(room.stats().coincident_pairs, 2, "two rugs, two pairs");
let p = room.coincident_pairs();
t::assert_eq([p[0].a, p[0].b, p[1].a, p[1].b], [r[0], rug, r[0], rug2], "sorted pairs");

// Solved under a lamp, the rug is lit and the floor beneath it is dark;
// the floor around it is lit.
let lamp = room.add_quad([1.5, 2.9, 1.5], [1, 0, 0], [0, 0, 1],
    material(#{ reflectance: [0.2, 0.2, 0.2], emission: [20, 20, 20] }));
let g = global_pass(room, #{ accuracy: "low" });
let under = g.radiosity(r[0], [1.5, 0, 1.5]);
let on = g.radiosity(rug, [1.5, 0, 1.5]);
let around = g.radiosity(r[0], [0.5, 0, 0.5]);
t::assert_true(on[0] > 0.1, `rug lit: ${on}`);
t::assert_true(under[0] < 1e-3 * on[0], `floor under the rug dark: ${under}`);
t::assert_true(around[0] > 0.1 * on[0], `floor around the rug lit: ${around}`);
t::assert_eq(room.coincident_pairs().len(), 2, "still listed after the solve");

// A copy keeps the stacking and its pairs, ids offset.
let copy = scene();
copy.add_quad([10, 0, 10], [0, 0, 1], [1, 0, 0], grey);
copy.add_scene(room);
let cp = copy.coincident_pairs();
t::assert_eq([cp[0].a, cp[0].b, cp[1].a, cp[1].b], [r[0] + 1, rug + 1, r[0] + 1, rug2 + 1], "copied pairs");

// 600 copies of one quad are 179,700 pairs, past the search's budget of
// 100,000 + 16 per polygon: the count in `stats` is unknown, `()`, and the
// other figures are still given; `coincident_pairs()` says why.
let pile = scene();
for k in 0..600 {
    pile.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], grey);
}
let st = pile.stats();
t::assert_eq(st.coincident_pairs, (), "count unknown");
t::assert_eq(st.polygons, 600, "polygons still counted");
let why = "";
try { pile.coincident_pairs(); } catch (e) { why = e; }
t::assert_true(why.contains("overlapping pairs among coincident polygons"), why);
