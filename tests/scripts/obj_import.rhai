// OBJ import through the script API: face order is polygon id order.
import "testing" as t;
let s = load_obj("data/cube_room.obj");
t::assert_eq(s.polygon_count(), 12, "polygons");
t::assert_eq(s.emitters(), [6], "the lamp is face 6");
let b = s.bounds();
t::assert_all_near(b.max, [4.0, 3.0, 4.0], 1e-12, "bounds");
