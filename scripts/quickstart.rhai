// penumbra quickstart: a small room lit by a ceiling panel, with a box.
// Run it with:  cargo run --release -- run scripts/quickstart.rhai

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

let b = s.bounds();
print(`${s}`);
print(`polygons:  ${s.polygon_count()}`);
print(`emitters:  ${s.emitters()}`);
print(`bounds:    ${b.min} .. ${b.max} (diagonal ${b.size} m)`);
print(`area:      ${s.total_area()} m²`);
print(`light:     polygon ${lamp}, normal ${s.polygon(lamp).normal}`);
