// Shared by the paper scripts: `import "common" as c;`

/// pyramid_floor with a taller pyramid (apex at y = 2.5 instead of 1.5).
/// The library scene's pyramid (apex 1.5) hides both shadows under its own
/// base: from either source (y = 4) the line over the apex lands inside the
/// base square, so the floor has no visible shadow and only 6 discontinuity
/// segments. Same floor, base, sources and materials otherwise.
fn pyramid_floor_tall() {
    let s = scene();
    s.add_quad([-5.0, 0.0, -5.0], [0.0, 0.0, 10.0], [10.0, 0.0, 0.0], material(#{ reflectance: [0.6, 0.6, 0.6] }));
    s.add_pyramid([[-1.0, 0.0, -1.0], [-1.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, -1.0]], [0.0, 2.5, 0.0],
                  material(#{ reflectance: [0.5, 0.5, 0.5] }));
    let light = material(#{ emission: [100.0, 100.0, 100.0] });
    for c in [[-1.5, -0.5], [1.2, 0.8]] {
        let y = 4.0;
        // Clockwise seen from above: faces down.
        s.add_polygon([[c[0] + 0.3, y, c[1] - 0.25], [c[0], y, c[1] + 0.35], [c[0] - 0.3, y, c[1] - 0.25]], light);
    }
    s
}

/// Formats x with `digits` decimals (for tables).
fn fmt(x, digits) {
    if type_of(x) == "i64" { return `${x}`; }
    let p = 10.0 ** digits;
    let r = (x * p).round() / p;
    `${r}`
}
