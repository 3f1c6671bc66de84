// The example of README.md.
import "shapes" as shapes;

let walls = material(#{ reflectance: [0.7, 0.7, 0.7] });
let s = scene();
s.add_room(vec3(-2, 0, -2.5), vec3(2, 3, 2.5), walls);      // faces point inward
shapes::light_panel(s, [0.0, 2.999, 0.0], 1.0, [30.0, 30.0, 30.0]);
s.add_box([-0.5, 0, -0.5], [0.5, 1, 0.5], material(#{ reflectance: [0.6, 0.15, 0.1] }));

print(`${s.polygon_count()} polygons, emitters ${s.emitters()}, bounds ${s.bounds()}`);
let rows = [];
for i in 0..s.polygon_count() { rows.push([i, s.polygon(i).area]); }
write_csv(out_path("polygons.csv"), ["id", "area"], rows);
