// penumbra quickstart: a small room lit by a ceiling panel, with a box;
// solves the global pass, renders out/quickstart.png and prints the
// statistics.  Run it with:  cargo run --release -- run scripts/quickstart.rhai

import "shapes" as shapes;

let walls = material(#{ reflectance: [0.7, 0.7, 0.7] });
let red = material(#{ reflectance: [0.6, 0.15, 0.1] });

let s = scene();
// A 4 m × 3 m × 5 m room, faces pointing inward (floor first).
let room = s.add_room(vec3(-2, 0, -2.5), vec3(2, 3, 2.5), walls);
// A 1 m square light just below the ceiling, facing down, 30 W/m².
let lamp = shapes::light_panel(s, [0.0, 2.999, 0.0], 1.0, [30.0, 30.0, 30.0]);
// A box on the floor.
let cube = s.add_box([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5], red);
print(`${s}`);

// Discontinuities from the lamp, then hierarchical radiosity on them.
let d = discontinuities(s, #{ sources: [lamp] });
print(`discontinuities: ${d.count()} (D0 ${d.count("D0")}, D1 ${d.count("D1")}, D2 ${d.count("D2")})`);
let g = global_pass(s, #{ accuracy: "medium", discontinuities: d });
print(`floor average radiosity: ${g.average_radiosity(room[0])}`);

let st = g.stats();
for k in st.keys() { print(`  ${k}: ${st[k]}`); }

let cam = camera(#{ eye: [1.6, 1.7, 2.3], target: [0.0, 0.6, 0.0], fov: 70, width: 320, height: 240 });
g.render(cam, #{ samples: 4, overlay: "discontinuities" }).save(out_path("quickstart.png"));
print("wrote out/quickstart.png");
