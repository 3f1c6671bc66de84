// Composite shapes built from the scene builders: `import "shapes" as shapes;`
// Every function adds to the scene it is given (scenes are shared handles)
// and returns the ids of the polygons it added. Positions are the centre of
// the footprint on the floor; +y is up; sizes in metres.

/// A table: a top slab and four square legs.
/// `at`: floor centre [x, y, z]; `w` × `d` top, `h` high.
fn table(s, at, w, d, h, mat) {
    let x = at[0]; let y = at[1]; let z = at[2];
    let t = 0.04;      // top thickness
    let l = 0.05;      // leg side
    let ids = s.add_box([x - w / 2.0, y + h - t, z - d / 2.0], [x + w / 2.0, y + h, z + d / 2.0], mat);
    for sx in [-1.0, 1.0] {
        for sz in [-1.0, 1.0] {
            let cx = x + sx * (w / 2.0 - l);
            let cz = z + sz * (d / 2.0 - l);
            ids += s.add_box([cx - l / 2.0, y, cz - l / 2.0], [cx + l / 2.0, y + h - t, cz + l / 2.0], mat);
        }
    }
    ids
}

/// A chair of seat size `w` × `w` at height `h`, with a back rest on the −z side.
fn chair(s, at, w, h, mat) {
    let ids = table(s, at, w, w, h, mat);
    let x = at[0]; let y = at[1]; let z = at[2];
    ids += s.add_box([x - w / 2.0, y + h, z - w / 2.0], [x + w / 2.0, y + 2.0 * h, z - w / 2.0 + 0.04], mat);
    ids
}

/// A shelf unit: two sides and `n` boards, `w` wide, `d` deep, `h` high.
fn shelf(s, at, w, d, h, n, mat) {
    let x = at[0]; let y = at[1]; let z = at[2];
    let t = 0.03;
    let ids = s.add_box([x - w / 2.0, y, z - d / 2.0], [x - w / 2.0 + t, y + h, z + d / 2.0], mat);
    ids += s.add_box([x + w / 2.0 - t, y, z - d / 2.0], [x + w / 2.0, y + h, z + d / 2.0], mat);
    for i in 0..n {
        let by = y + (h - t) * i.to_float() / (n - 1).max(1).to_float();
        ids += s.add_box([x - w / 2.0 + t, by, z - d / 2.0], [x + w / 2.0 - t, by + t, z + d / 2.0], mat);
    }
    ids
}

/// A flight of `n` steps rising along +z from `at`, each `w` wide, `run`
/// deep and `rise` high (solid blocks).
fn stairs(s, at, w, n, run, rise, mat) {
    let x = at[0]; let y = at[1]; let z = at[2];
    let ids = [];
    for i in 0..n {
        let k = i.to_float();
        ids += s.add_box([x - w / 2.0, y, z + k * run], [x + w / 2.0, y + (k + 1.0) * rise, z + (k + 1.0) * run], mat);
    }
    ids
}

/// A downward-facing square light panel of side `size` whose centre is at
/// `at` (e.g. just below a ceiling), emitting `exitance` [r, g, b] W/m².
/// Returns its id.
fn light_panel(s, at, size, exitance) {
    let x = at[0]; let y = at[1]; let z = at[2];
    let h = size / 2.0;
    // u × v = x × z points down (−y), so the panel lights the room below.
    s.add_quad([x - h, y, z - h], [size, 0.0, 0.0], [0.0, 0.0, size], emitter(exitance))
}

/// A room of `w` × `h` × `d` with its floor centred on the origin, walls
/// of material `walls`, and a ceiling light panel of side `light` emitting
/// `exitance`. Returns `#{ room: ids, light: id }`.
fn lit_room(s, w, h, d, walls, light, exitance) {
    let room = s.add_room([-w / 2.0, 0.0, -d / 2.0], [w / 2.0, h, d / 2.0], walls);
    let lamp = light_panel(s, [0.0, h - 0.001, 0.0], light, exitance);
    #{ room: room, light: lamp }
}
