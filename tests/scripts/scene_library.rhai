// The scene library: sizes and emitters.
import "testing" as t;
import "scenes" as scenes;

let c = scenes::cornell_box();
t::assert_eq(c.scene.polygon_count(), 19, "Cornell box: 5 walls (the red one is not planar: 2 triangles), lamp, 2 blocks of 6");
t::assert_eq(c.scene.emitters(), [c.light], "one lamp");
t::assert_near(c.scene.polygon(c.light).normal[1], -1.0, 1e-9, "the lamp faces down");
t::assert_near(c.scene.polygon(c.floor).normal[1], 1.0, 1e-9, "the floor faces up");
let p = scenes::pyramid_floor();
t::assert_true(p.emitters().len() == 2, "two triangular sources");
t::assert_true(scenes::exhibit_room().polygon_count() > 6, "exhibit room");
let g = scenes::gallery();
t::assert_between(g.polygon_count(), 1500, 1900, "gallery size");
t::assert_true(scenes::gallery(#{ groups: 1, shelves: 0 }).polygon_count() < g.polygon_count(), "gallery options");
let e = "";
try { scene_library("attic"); } catch (x) { e = x; }
t::assert_true(e.contains("\"gallery\""), e);
