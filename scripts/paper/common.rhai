// Shared by the paper scripts: `import "common" as c;`

/// The paper's Figures 3–4 scene. The library's pyramid now has its apex
/// at y = 2.5 (at 1.5 both shadows fell inside the pyramid's own base);
/// this name is kept for the scripts.
fn pyramid_floor_tall() { scene_library("pyramid_floor") }

/// Formats x with `digits` decimals (for tables).
fn fmt(x, digits) {
    if type_of(x) == "i64" { return `${x}`; }
    let p = 10.0 ** digits;
    let r = (x * p).round() / p;
    `${r}`
}
