// Import a scene from OBJ/MTL (Kd = reflectance, Ke = emission) and describe it.
let s = load_obj("data/cube_room.obj");
print(`${s.polygon_count()} polygons from OBJ, emitters ${s.emitters()}`);
print(`bounds ${s.bounds()}`);
for d in s.diagnostics() { print(`warning: ${d}`); }
