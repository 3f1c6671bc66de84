// The composite shapes of the standard library.
import "shapes" as shapes;
import "testing" as t;

let wood = material(#{ reflectance: [0.5, 0.35, 0.2] });
let s = scene();
let r = shapes::lit_room(s, 4.0, 3.0, 5.0, material(#{ reflectance: 0.7 }), 1.0, [20.0, 20.0, 20.0]);
t::assert_eq(r.room.len(), 6, "room faces");
t::assert_eq(s.emitters(), [r.light], "the panel is the only emitter");
t::assert_all_near(s.polygon(r.light).normal, [0.0, -1.0, 0.0], 1e-12, "panel faces down");

t::assert_eq(shapes::table(s, [0.0, 0.0, 0.0], 1.2, 0.8, 0.75, wood).len(), 30, "table = top + 4 legs");
t::assert_eq(shapes::chair(s, [1.0, 0.0, 1.0], 0.45, 0.45, wood).len(), 36, "chair = table + back");
t::assert_eq(shapes::shelf(s, [-1.5, 0.0, -2.0], 1.0, 0.3, 2.0, 4, wood).len(), 36, "shelf = 2 sides + 4 boards");
t::assert_eq(shapes::stairs(s, [1.5, 0.0, -2.0], 0.8, 5, 0.25, 0.18, wood).len(), 30, "stairs = 5 blocks");

// Everything stays inside the room.
let b = s.bounds();
t::assert_all_near(b.min, [-2.0, 0.0, -2.5], 1e-9, "inside the room (min)");
t::assert_all_near(b.max, [2.0, 3.0, 2.5], 1e-9, "inside the room (max)");
