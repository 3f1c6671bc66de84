//! Bindings for the `local` stage (see API.md): `local_pass(g, #{...})`,
//! `solve(s, #{...})` and the queries and outputs of a [`LocalHandle`]
//! (`m.radiosity`, `m.radiosity_bound`, `m.triangles`, `m.stats`,
//! `m.render`, `m.polygon_image`, `m.save_mesh`). Registered by
//! [`super::create_engine`].
//!
//! A local solution keeps the [`GlobalHandle`] it was shaded from (scene
//! snapshot, tracer, discontinuities, global solution), so error bounds,
//! renders and overlays reuse them instead of rebuilding anything.

use super::ScriptContext;
use super::convert::{RhaiResult, color_to_array, point_to_array, runtime_error, to_point};
use super::disc::{DiscHandle, polygon_id};
use super::global::{
    DiscChoice, GLOBAL_KEYS, GlobalHandle, read_disc_choice, resolve_disc, run_global,
};
use super::lib_error;
use super::options::Options;
use super::render::{render_options, writable};
use crate::disc::{DiscontinuitySet, Order};
use crate::geom::{DVec2, DVec3};
use crate::local::{
    EdgeClass, LocalOptions, LocalSolution, MeshDiscontinuities, Method, local_pass,
};
use crate::render::{
    Camera, DisplayMesh, EdgeClass as OverlayClass, Image, MeshSaveOptions, OverlaySegment,
    PlaneOptions, PlaneSegment, Tonemap, draw_overlay, polygon_edge_segments, polygon_image,
    render, save_mesh_with, segments_from_discontinuities,
};
use crate::scene::{PolygonId, Spectrum};
use rhai::{Array, Dynamic, Engine, FuncRegistration, Map};
use std::collections::BTreeSet;
use std::sync::Arc;

/// A local solution with the global solution (and through it the scene,
/// tracer and discontinuities) it was computed from.
#[derive(Clone, Debug)]
pub struct LocalHandle {
    /// The global solution the local pass shaded from.
    pub global: GlobalHandle,
    /// The discontinuity set whose segments constrain the mesh (filtered
    /// by `mode`), if any.
    pub discontinuities: Option<DiscHandle>,
    /// Which of those segments became mesh constraints.
    pub mode: MeshDiscontinuities,
    /// The solution.
    pub solution: Arc<LocalSolution>,
}

/// The valid keys of `local_pass`'s options.
pub const LOCAL_KEYS: &[&str] = &[
    "method",
    "discontinuities",
    "adaptive",
    "adaptive_tolerance",
    "max_rounds",
    "min_angle",
    "max_triangles",
    "max_area_fraction",
    "max_elements",
];

/// Largest `min_angle` accepted (degrees): above this Delaunay refinement
/// need not terminate.
pub const MAX_MIN_ANGLE: f64 = 34.0;

/// Most triangles per polygon accepted for `max_triangles`.
pub const MAX_TRIANGLES: i64 = 1 << 20;

/// Most triangles `save_mesh` writes (16 Mi, about 1 GB while built):
/// the display mesh is counted before it is built.
const MAX_EXPORT_TRIANGLES: usize = 1 << 24;

/// Most display subdivisions per element edge accepted by `save_mesh`.
pub const MAX_SUBDIVISIONS: i64 = 16;

/// The valid keys of `solve`: the global keys and the local ones.
pub fn solve_keys() -> Vec<&'static str> {
    let mut keys: Vec<&'static str> = GLOBAL_KEYS.to_vec();
    for k in LOCAL_KEYS {
        if !keys.contains(k) {
            keys.push(k);
        }
    }
    keys
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::A => "A",
        Method::B => "B",
        Method::C => "C",
        Method::D => "D",
    }
}

fn mode_name(m: MeshDiscontinuities) -> &'static str {
    match m {
        MeshDiscontinuities::None => "none",
        MeshDiscontinuities::D0 => "d0",
        MeshDiscontinuities::All => "all",
    }
}

fn edge_name(e: EdgeClass) -> &'static str {
    match e {
        EdgeClass::Boundary => "boundary",
        EdgeClass::D0 => "D0",
        EdgeClass::D1 => "D1",
        EdgeClass::D2 => "D2",
        EdgeClass::None => "mesh",
    }
}

fn overlay_class(e: EdgeClass) -> OverlayClass {
    match e {
        EdgeClass::D0 => OverlayClass::D0,
        EdgeClass::D1 => OverlayClass::D1,
        EdgeClass::D2 => OverlayClass::D2,
        EdgeClass::Boundary | EdgeClass::None => OverlayClass::Mesh,
    }
}

/// Reads the local options other than `discontinuities` (see
/// [`LOCAL_KEYS`]).
pub fn read_local_options(o: &Options, call: &str) -> RhaiResult<LocalOptions> {
    let mut l = LocalOptions::default();
    if let Some(v) = o.dynamic("method") {
        l.method = v
            .clone()
            .into_string()
            .ok()
            .and_then(|s| Method::parse(&s))
            .ok_or_else(|| {
                let got = if v.is_string() {
                    format!("\"{v}\"")
                } else {
                    super::convert::type_of(&v)
                };
                runtime_error(format!(
                    "{call}: expected one of \"A\", \"B\", \"C\", \"D\" for `method`, got {got}"
                ))
            })?;
    }
    if let Some(t) = o.positive("adaptive_tolerance")? {
        l.adaptive_tolerance = Some(t);
    }
    if o.bool("adaptive")? == Some(false) {
        l.adaptive_tolerance = None;
    }
    if let Some(r) = o.int("max_rounds")? {
        if !(1..=64).contains(&r) {
            return Err(runtime_error(format!(
                "{call}: expected an integer in 1..=64 for `max_rounds`, got {r}"
            )));
        }
        l.max_rounds = r as usize;
    }
    if let Some(a) = o.number("min_angle")? {
        if !(0.0..=MAX_MIN_ANGLE).contains(&a) {
            return Err(runtime_error(format!(
                "{call}: expected degrees in [0, {MAX_MIN_ANGLE}] for `min_angle`, got {a}"
            )));
        }
        l.mesh.min_angle_deg = a;
    }
    if let Some(t) = o.int("max_triangles")? {
        if !(1..=MAX_TRIANGLES).contains(&t) {
            return Err(runtime_error(format!(
                "{call}: expected an integer in 1..={MAX_TRIANGLES} for `max_triangles`, got {t}"
            )));
        }
        l.mesh.max_triangles = usize::try_from(t).unwrap_or(usize::MAX);
    }
    if let Some(x) = o.int("max_elements")? {
        if x < 1 {
            return Err(runtime_error(format!(
                "{call}: expected a positive integer for `max_elements`, got {x}"
            )));
        }
        l.max_elements = usize::try_from(x).unwrap_or(usize::MAX);
    }
    if let Some(f) = o.number("max_area_fraction")? {
        if !(f > 0.0 && f <= 1.0) {
            return Err(runtime_error(format!(
                "{call}: expected a number in (0, 1] for `max_area_fraction`, got {f}"
            )));
        }
        l.mesh.max_area_fraction = f;
    }
    Ok(l)
}

/// True when `set` holds every order in `orders`.
fn has_orders(set: &DiscontinuitySet, orders: &[Order]) -> bool {
    orders.iter().all(|o| set.orders.contains(o))
}

/// Runs the local pass over `g` with the options in `o` (keys of
/// [`LOCAL_KEYS`]; other keys are ignored, so `solve` can share its map).
///
/// `discontinuities`: a set (located on the same scene), `"none"`, `"d0"`
/// (D0 segments only) or `"all"`; `"d0"`/`"all"` reuse the global
/// solution's set when it holds those orders and locate them otherwise.
/// Without the key the global solution's set is used with every order (no
/// constraints when it has none).
pub fn run_local(
    ctx: &ScriptContext,
    call: &str,
    g: &GlobalHandle,
    o: &Options,
) -> RhaiResult<LocalHandle> {
    let mut opts = read_local_options(o, call)?;
    let default = match &g.discontinuities {
        Some(d) => DiscChoice::Given(d.clone()),
        None => DiscChoice::None,
    };
    let choice = read_disc_choice(o, call, default)?;
    let (mode, disc) = match choice {
        DiscChoice::None => (MeshDiscontinuities::None, None),
        DiscChoice::Given(d) => (
            MeshDiscontinuities::All,
            resolve_disc(ctx, call, DiscChoice::Given(d), &g.scene, &g.tracer, None)?,
        ),
        DiscChoice::Locate(orders) => {
            let mode = if orders == [Order::D0] {
                MeshDiscontinuities::D0
            } else {
                MeshDiscontinuities::All
            };
            let reuse = g
                .discontinuities
                .as_ref()
                .filter(|d| has_orders(&d.set, &orders))
                .cloned();
            let disc = match reuse {
                Some(d) => Some(d),
                None => resolve_disc(
                    ctx,
                    call,
                    DiscChoice::Locate(orders),
                    &g.scene,
                    &g.tracer,
                    Some(g.solution.primary_sources.clone()),
                )?,
            };
            (mode, disc)
        }
    };
    opts.discontinuities = mode;
    let set = disc.as_ref().map(|d| d.set.as_ref());
    let solution = local_pass(&g.scene, &g.tracer, &g.solution, set, &opts, ctx.control())
        .map_err(|e| lib_error(call, e))?;
    Ok(LocalHandle {
        global: g.clone(),
        discontinuities: disc,
        mode,
        solution: Arc::new(solution),
    })
}

/// `solve(s, #{...})`: discontinuities → global pass → local pass, with the
/// union of the global and local keys (see [`solve_keys`]).
fn solve(ctx: &ScriptContext, s: &super::SceneHandle, map: Map) -> RhaiResult<LocalHandle> {
    let call = "solve";
    let keys = solve_keys();
    let o = Options::new(call, map, &keys)?;
    let g = run_global(ctx, call, s.stacked_snapshot(ctx.control())?, &o)?;
    // The local pass meshes with what the global pass used (the same
    // `discontinuities` choice), so nothing is located twice.
    let default = match &g.discontinuities {
        Some(d) => DiscChoice::Given(d.clone()),
        None => DiscChoice::None,
    };
    let choice = read_disc_choice(&o, call, default)?;
    let mode = match choice {
        DiscChoice::None => MeshDiscontinuities::None,
        DiscChoice::Locate(orders) if orders == [Order::D0] => MeshDiscontinuities::D0,
        _ => MeshDiscontinuities::All,
    };
    let mut opts = read_local_options(&o, call)?;
    opts.discontinuities = mode;
    let disc = match mode {
        MeshDiscontinuities::None => None,
        _ => g.discontinuities.clone(),
    };
    let set = disc.as_ref().map(|d| d.set.as_ref());
    let solution = local_pass(&g.scene, &g.tracer, &g.solution, set, &opts, ctx.control())
        .map_err(|e| lib_error(call, e))?;
    Ok(LocalHandle {
        global: g,
        discontinuities: disc,
        mode,
        solution: Arc::new(solution),
    })
}

/// A checked polygon id and a point on it, for the point queries.
/// A polygon id given as any value: an integer below the polygon count.
fn id_of(m: &LocalHandle, call: &str, id: &Dynamic) -> RhaiResult<PolygonId> {
    let i = id.as_int().map_err(|_| {
        runtime_error(format!(
            "{call}: expected an integer polygon id, got {}",
            super::convert::type_of(id)
        ))
    })?;
    polygon_id(call, i, m.global.scene.polygon_count())
}

/// `e` with its message prefixed by `call: ` (other errors unchanged).
fn prefixed(call: &str, e: rhai::EvalAltResult) -> Box<rhai::EvalAltResult> {
    match e {
        rhai::EvalAltResult::ErrorRuntime(m, p) => Box::new(rhai::EvalAltResult::ErrorRuntime(
            format!("{call}: {m}").into(),
            p,
        )),
        other => Box::new(other),
    }
}

fn point_on(
    m: &LocalHandle,
    call: &str,
    id: &Dynamic,
    p: &Dynamic,
) -> RhaiResult<(PolygonId, DVec3)> {
    let id = id_of(m, call, id)?;
    let p = to_point(p, "point").map_err(|e| prefixed(call, *e))?;
    if !p.is_finite() {
        return Err(runtime_error(format!(
            "{call}: expected a finite point, got {p}"
        )));
    }
    Ok((id, p))
}

fn not_on(call: &str, id: PolygonId, p: DVec3) -> Box<rhai::EvalAltResult> {
    runtime_error(format!(
        "{call}: the point {p} is not on polygon {id} (project it onto the polygon's plane inside its outline)"
    ))
}

fn radiosity(m: &LocalHandle, id: Dynamic, p: Dynamic) -> RhaiResult<Array> {
    let call = "radiosity";
    let (id, p) = point_on(m, call, &id, &p)?;
    m.solution
        .radiosity(id, p)
        .map(color_to_array)
        .ok_or_else(|| not_on(call, id, p))
}

fn radiosity_bound(m: &LocalHandle, id: Dynamic, p: Dynamic) -> RhaiResult<Array> {
    let call = "radiosity_bound";
    let (id, p) = point_on(m, call, &id, &p)?;
    if m.solution.radiosity(id, p).is_none() {
        return Err(not_on(call, id, p));
    }
    let g = &m.global;
    Ok(color_to_array(m.solution.radiosity_bound(
        &g.scene,
        &g.tracer,
        &g.solution,
        id,
        p,
    )))
}

fn uv_array(p: DVec2) -> Dynamic {
    Dynamic::from_array(vec![p.x.into(), p.y.into()])
}

fn triangles(m: &LocalHandle, id: Dynamic) -> RhaiResult<Array> {
    let id = id_of(m, "triangles", &id)?;
    Ok(m.solution
        .triangles(id)
        .into_iter()
        .map(|t| {
            let mut map = Map::new();
            let local: Array = t.local.iter().map(|&p| uv_array(p)).collect();
            let world: Array = t
                .world
                .iter()
                .map(|&p| Dynamic::from_array(point_to_array(p)))
                .collect();
            let values: Array = t
                .values
                .iter()
                .map(|&v| Dynamic::from_array(color_to_array(v)))
                .collect();
            let edges: Array = t
                .edges
                .iter()
                .map(|&e| Dynamic::from(edge_name(e)))
                .collect();
            map.insert("local".into(), Dynamic::from_array(local));
            map.insert("world".into(), Dynamic::from_array(world));
            map.insert("values".into(), Dynamic::from_array(values));
            map.insert("edges".into(), Dynamic::from_array(edges));
            Dynamic::from_map(map)
        })
        .collect())
}

fn stats(m: &LocalHandle) -> Map {
    let s = &m.solution.stats;
    let int = |x: usize| Dynamic::from_int(i64::try_from(x).unwrap_or(i64::MAX));
    let mut map = Map::new();
    map.insert(
        "method".into(),
        Dynamic::from(method_name(m.solution.method)),
    );
    map.insert("discontinuities".into(), Dynamic::from(mode_name(m.mode)));
    map.insert("input_polygons".into(), int(m.global.scene.polygon_count()));
    let segments = match (&m.discontinuities, m.mode) {
        (None, _) | (_, MeshDiscontinuities::None) => 0,
        (Some(d), MeshDiscontinuities::D0) => d.set.count_order(Order::D0),
        (Some(d), MeshDiscontinuities::All) => d.set.count(),
    };
    map.insert("discontinuity_segments".into(), int(segments));
    map.insert("cdt_elements".into(), int(s.elements));
    map.insert("nodes".into(), int(s.nodes));
    map.insert("shading_calls".into(), int(s.shading_calls));
    map.insert("recomputed_form_factors".into(), int(s.form_factors));
    map.insert(
        "recomputed_visibility_terms".into(),
        int(s.visibility_terms),
    );
    map.insert("lost_constraint_pieces".into(), int(s.lost_pieces));
    let mut secs = Map::new();
    secs.insert(
        "triangulation".into(),
        Dynamic::from_float(s.seconds_triangulation),
    );
    secs.insert("shading".into(), Dynamic::from_float(s.seconds_shading));
    secs.insert("total".into(), Dynamic::from_float(s.seconds_total));
    map.insert("seconds".into(), Dynamic::from_map(secs));
    map
}

/// The radiosity callback of renders: the interpolant, falling back on the
/// global leaf for points the mesh misses by rounding, else black.
fn shade_fn(m: &LocalHandle) -> impl Fn(PolygonId, DVec3) -> Spectrum + Sync + '_ {
    move |id, p| {
        m.solution
            .radiosity(id, p)
            .or_else(|| m.global.solution.radiosity(id, p))
            .unwrap_or(Spectrum::ZERO)
    }
}

/// Element edges of polygon `id` (each shared edge once), in its frame.
fn mesh_edges(m: &LocalHandle, id: PolygonId) -> Vec<(DVec2, DVec2, EdgeClass)> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::new();
    for t in m.solution.triangles(id) {
        for i in 0..3 {
            let (a, b) = (t.local[i], t.local[(i + 1) % 3]);
            let key = {
                let ka = [a.x.to_bits(), a.y.to_bits()];
                let kb = [b.x.to_bits(), b.y.to_bits()];
                if ka <= kb { (ka, kb) } else { (kb, ka) }
            };
            if seen.insert(key) {
                out.push((a, b, t.edges[i]));
            }
        }
    }
    out
}

/// Overlay choices of `m.render` and `m.polygon_image`.
const OVERLAYS: &[&str] = &["none", "mesh", "edges", "discontinuities"];

/// Reads `overlay`: `true` (the mesh), `false`, or one of [`OVERLAYS`].
fn read_overlay(o: &Options, call: &str) -> RhaiResult<String> {
    match o.dynamic("overlay") {
        None => Ok("none".into()),
        Some(v) if v.is_bool() => Ok(if v.as_bool().unwrap_or(false) {
            "mesh".into()
        } else {
            "none".into()
        }),
        Some(v) => o
            .choice("overlay", OVERLAYS)
            .map(|c| c.unwrap_or_else(|| "none".into()))
            .map_err(|_| {
                runtime_error(format!(
                    "{call}: expected true, false or one of \"none\", \"mesh\", \"edges\", \"discontinuities\" for `overlay`, got {}",
                    if v.is_string() {
                        format!("\"{v}\"")
                    } else {
                        super::convert::type_of(&v)
                    }
                ))
            }),
    }
}

fn render_local(ctx: &ScriptContext, m: &LocalHandle, cam: &Camera, map: Map) -> RhaiResult<Image> {
    let call = "render";
    let o = Options::new(call, map, &["samples", "overlay"])?;
    let ropts = render_options(&o, call, ctx.limits())?;
    let overlay = read_overlay(&o, call)?;
    let g = &m.global;
    let mut img = render(&g.tracer, &g.scene, cam, &ropts, shade_fn(m), ctx.control())
        .map_err(|e| lib_error(call, e))?;
    let segs: Vec<OverlaySegment> = match overlay.as_str() {
        "mesh" => (0..g.scene.polygon_count())
            .flat_map(|id| {
                let f = g.scene.polygons[id].frame;
                mesh_edges(m, id)
                    .into_iter()
                    .map(move |(a, b, c)| OverlaySegment {
                        a: f.to_world(a),
                        b: f.to_world(b),
                        class: overlay_class(c),
                    })
            })
            .collect(),
        "edges" => polygon_edge_segments(&g.scene),
        "discontinuities" => match &m.discontinuities {
            Some(d) => segments_from_discontinuities(&g.scene, &d.set),
            None => Vec::new(),
        },
        _ => Vec::new(),
    };
    if !segs.is_empty() {
        draw_overlay(&mut img, &g.tracer, cam, &segs, ctx.control())
            .map_err(|e| lib_error(call, e))?;
    }
    Ok(img)
}

fn image_side(o: &Options, call: &str, key: &str, default: u32) -> RhaiResult<u32> {
    match o.int(key)? {
        None => Ok(default),
        Some(v) => u32::try_from(v).ok().filter(|&x| x > 0).ok_or_else(|| {
            runtime_error(format!(
                "{call}: expected a positive integer for `{key}`, got {v}"
            ))
        }),
    }
}

fn polygon_image_local(
    ctx: &ScriptContext,
    m: &LocalHandle,
    id: Dynamic,
    map: Map,
) -> RhaiResult<Image> {
    let call = "polygon_image";
    let o = Options::new(call, map, &["width", "height", "samples", "overlay"])?;
    let id = id_of(m, call, &id)?;
    let defaults = PlaneOptions::default();
    let opts = PlaneOptions {
        width: image_side(&o, call, "width", defaults.width)?,
        height: image_side(&o, call, "height", defaults.height)?,
        render: render_options(&o, call, ctx.limits())?,
        ..defaults
    };
    ctx.limits()
        .check_image_pixels(call, opts.width, opts.height)
        .map_err(runtime_error)?;
    let overlay = read_overlay(&o, call)?;
    let segs: Vec<PlaneSegment> = match overlay.as_str() {
        "mesh" => mesh_edges(m, id)
            .into_iter()
            .map(|(a, b, c)| PlaneSegment {
                a,
                b,
                class: overlay_class(c),
            })
            .collect(),
        "edges" => {
            let pts = &m.global.scene.polygons[id].outline.points;
            (0..pts.len())
                .map(|i| PlaneSegment {
                    a: pts[i],
                    b: pts[(i + 1) % pts.len()],
                    class: OverlayClass::Mesh,
                })
                .collect()
        }
        "discontinuities" => match &m.discontinuities {
            Some(d) => crate::render::plane_segments(d.set.segments(id)),
            None => Vec::new(),
        },
        _ => Vec::new(),
    };
    polygon_image(
        &m.global.scene,
        id,
        &opts,
        shade_fn(m),
        &segs,
        ctx.control(),
    )
    .map(|(img, _)| img)
    .map_err(|e| lib_error(call, e))
}

fn save_mesh_local(
    ctx: &ScriptContext,
    m: &LocalHandle,
    path: &str,
    map: Map,
) -> RhaiResult<String> {
    let call = "save_mesh";
    let o = Options::new(call, map, &["subdivisions", "exposure", "tonemap", "ascii"])?;
    let k = o.int("subdivisions")?.unwrap_or(2);
    if !(1..=MAX_SUBDIVISIONS).contains(&k) {
        return Err(runtime_error(format!(
            "{call}: expected an integer in 1..={MAX_SUBDIVISIONS} for `subdivisions`, got {k}"
        )));
    }
    let mut opts = MeshSaveOptions {
        exposure: o.number("exposure")?,
        ply_ascii: o.bool("ascii")?.unwrap_or(false),
        ..Default::default()
    };
    if let Some(t) = o.choice("tonemap", &Tonemap::NAMES)? {
        opts.tonemap = Tonemap::parse(&t).unwrap_or_default();
    }
    let ext = std::path::Path::new(path)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !crate::render::MESH_EXTENSIONS.contains(&ext.as_str()) {
        return Err(runtime_error(format!(
            "{call}: cannot tell the mesh format of `{path}`; expected a .glb or .ply file"
        )));
    }
    let resolved = writable(ctx, call, path)?;
    // Counted before the mesh is built: at 16 subdivisions each element
    // becomes 256 triangles and 153 vertices (about 10 KB).
    let elements: usize = m.solution.polygons.iter().map(|p| p.mesh.len()).sum();
    let k = k as usize;
    let triangles = elements.saturating_mul(k * k);
    if triangles > MAX_EXPORT_TRIANGLES {
        return Err(runtime_error(format!(
            "{call}: {elements} elements × {k}² subdivisions is {triangles} triangles, more than \
             {MAX_EXPORT_TRIANGLES}; use fewer `subdivisions`"
        )));
    }
    let (positions, radiosity, triangles) = m
        .solution
        .display_mesh_with(k, ctx.control())
        .map_err(|e| lib_error(call, e))?;
    let mesh = DisplayMesh {
        positions,
        radiosity,
        triangles,
    };
    save_mesh_with(&mesh, &resolved, &opts, ctx.control()).map_err(|e| lib_error(call, e))?;
    Ok(resolved.display().to_string())
}

fn summary(m: &LocalHandle) -> String {
    let s = &m.solution.stats;
    format!(
        "local_solution(method {}, {} polygons, {} elements)",
        method_name(m.solution.method),
        m.solution.polygons.len(),
        s.elements
    )
}

/// Registers the `local` stage's types and functions.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    engine
        .register_type_with_name::<LocalHandle>("LocalSolution")
        .register_fn("to_string", |m: &mut LocalHandle| summary(m))
        .register_fn("to_debug", |m: &mut LocalHandle| summary(m));
    let c = ctx.clone();
    FuncRegistration::new("local_pass")
        .with_comments([
            "/// Reshades a discontinuity-conforming mesh of quadratic elements: `local_pass(g, #{ method: \"A\"/\"B\"/\"C\"/\"D\" (default D), discontinuities: set or \"none\"/\"d0\"/\"all\", adaptive (default true), adaptive_tolerance (relative, default 0.05), max_rounds (default 2), min_angle (degrees), max_triangles (per polygon), max_area_fraction, max_elements (all polygons, default 8 million: past it the pass stops with an error) })`; every key optional. Without `discontinuities` the global solution's set constrains the mesh.",
        ])
        .with_params_info(["g: GlobalSolution", "options: Map", "LocalSolution"])
        .register_into_engine(
            engine,
            move |g: &mut GlobalHandle, map: Map| -> RhaiResult<LocalHandle> {
                let o = Options::new("local_pass", map, LOCAL_KEYS)?;
                run_local(&c, "local_pass", g, &o)
            },
        );
    let c = ctx.clone();
    FuncRegistration::new("local_pass")
        .with_comments([
            "/// The local pass with method D and the global solution's discontinuities.",
        ])
        .with_params_info(["g: GlobalSolution", "LocalSolution"])
        .register_into_engine(
            engine,
            move |g: &mut GlobalHandle| -> RhaiResult<LocalHandle> {
                run_local(&c, "local_pass", g, &Options::empty("local_pass"))
            },
        );
    FuncRegistration::new("local_pass")
        .with_comments(["/// An error: the local pass needs a global solution (`local_pass(global_pass(s), ...)` or `solve(s, ...)`)."])
        .with_params_info(["s: Scene", "options: Map", "LocalSolution"])
        .register_into_engine(
            engine,
            |_: &mut super::SceneHandle, _: Map| -> RhaiResult<LocalHandle> {
                Err(runtime_error(
                    "local_pass: expected a global solution as the first argument, got a scene; use local_pass(global_pass(s), #{...}) or solve(s, #{...})",
                ))
            },
        );
    let c = ctx.clone();
    FuncRegistration::new("solve")
        .with_comments([
            "/// Discontinuities, global pass and local pass in one call: `solve(s, #{ accuracy, method, ... })` takes every key of `global_pass` and `local_pass`.",
        ])
        .with_params_info(["s: Scene", "options: Map", "LocalSolution"])
        .register_into_engine(
            engine,
            move |s: &mut super::SceneHandle, map: Map| solve(&c, s, map),
        );
    let c = ctx.clone();
    FuncRegistration::new("solve")
        .with_comments(["/// Every stage with its defaults (medium accuracy, method D)."])
        .with_params_info(["s: Scene", "LocalSolution"])
        .register_into_engine(engine, move |s: &mut super::SceneHandle| {
            solve(&c, s, Map::new())
        });
    FuncRegistration::new("radiosity")
        .with_comments([
            "/// Radiosity [r,g,b] of the quadratic interpolant at `point` on polygon `id`.",
        ])
        .with_params_info(["id: i64", "point: Vec3", "Array"])
        .register_into_engine(engine, |m: &mut LocalHandle, id: Dynamic, p: Dynamic| {
            radiosity(m, id, p)
        });
    FuncRegistration::new("radiosity_bound")
        .with_comments(["/// The Shade error bound [r,g,b] (paper eqs. 2–4 for the solution's method) at `point` on polygon `id`; it bounds the error of the shaded value at that point, not the interpolation error between nodes."])
        .with_params_info(["id: i64", "point: Vec3", "Array"])
        .register_into_engine(engine, |m: &mut LocalHandle, id: Dynamic, p: Dynamic| {
            radiosity_bound(m, id, p)
        });
    FuncRegistration::new("triangles")
        .with_comments(["/// Elements of polygon `id`: array of `#{ local: [[u,v] ×3], world: [[x,y,z] ×3], values: [[r,g,b] ×6] (corners, then midpoints of edges 0→1, 1→2, 2→0), edges: [class ×3] }` with classes \"D0\"/\"D1\"/\"D2\"/\"mesh\"/\"boundary\" (edge i from corner i to i+1)."])
        .with_params_info(["id: i64", "Array"])
        .register_into_engine(engine, |m: &mut LocalHandle, id: Dynamic| triangles(m, id));
    FuncRegistration::new("stats")
        .with_comments([
            "/// Statistics named as in the paper's tables: `#{ method, discontinuities, input_polygons, discontinuity_segments, cdt_elements, nodes, shading_calls, recomputed_form_factors, recomputed_visibility_terms, lost_constraint_pieces, seconds: #{ triangulation, shading, total } }` (triangulation and shading seconds are summed over polygons).",
        ])
        .with_params_info(["Map"])
        .register_into_engine(engine, |m: &mut LocalHandle| stats(m));
    let c = ctx.clone();
    FuncRegistration::new("render")
        .with_comments(["/// Renders radiance B/π of the quadratic interpolant: `m.render(cam, #{ samples: 4, overlay: true/false or \"none\"/\"mesh\"/\"edges\"/\"discontinuities\" })` (`true` = the mesh: D0 red, D1/D2 yellow, other edges grey)."])
        .with_params_info(["cam: Camera", "options: Map", "Image"])
        .register_into_engine(engine, move |m: &mut LocalHandle, cam: Camera, map: Map| {
            render_local(&c, m, &cam, map)
        });
    let c = ctx.clone();
    FuncRegistration::new("render")
        .with_comments([
            "/// Renders radiance B/π of the quadratic interpolant with 4 samples per pixel.",
        ])
        .with_params_info(["cam: Camera", "Image"])
        .register_into_engine(engine, move |m: &mut LocalHandle, cam: Camera| {
            render_local(&c, m, &cam, Map::new())
        });
    let c = ctx.clone();
    FuncRegistration::new("polygon_image")
        .with_comments(["/// Polygon `id` seen in its own plane (u right, v up): `m.polygon_image(id, #{ width: 256, height: 256, samples: 4, overlay: true/false or \"none\"/\"mesh\"/\"edges\"/\"discontinuities\" })`."])
        .with_params_info(["id: i64", "options: Map", "Image"])
        .register_into_engine(engine, move |m: &mut LocalHandle, id: Dynamic, map: Map| {
            polygon_image_local(&c, m, id, map)
        });
    let c = ctx.clone();
    FuncRegistration::new("polygon_image")
        .with_comments(["/// Polygon `id` seen in its own plane, 256×256."])
        .with_params_info(["id: i64", "Image"])
        .register_into_engine(engine, move |m: &mut LocalHandle, id: Dynamic| {
            polygon_image_local(&c, m, id, Map::new())
        });
    let c = ctx.clone();
    FuncRegistration::new("save_mesh")
        .with_comments(["/// Writes the solution as a display mesh, glTF binary (.glb) or PLY (.ply) by extension, atomically; returns the path written."])
        .with_params_info(["path: &str", "String"])
        .register_into_engine(engine, move |m: &mut LocalHandle, path: &str| {
            save_mesh_local(&c, m, path, Map::new())
        });
    let c = ctx.clone();
    FuncRegistration::new("save_mesh")
        .with_comments(["/// `m.save_mesh(path, #{ subdivisions: 2 (flat triangles per element edge, 1..=16), exposure (stops), tonemap, ascii (PLY) })`."])
        .with_params_info(["path: &str", "options: Map", "String"])
        .register_into_engine(
            engine,
            move |m: &mut LocalHandle, path: &str, map: Map| save_mesh_local(&c, m, path, map),
        );
    FuncRegistration::new("method")
        .with_comments(["/// The shading method used: \"A\", \"B\", \"C\" or \"D\"."])
        .with_params_info(["String"])
        .register_into_engine(engine, |m: &mut LocalHandle| {
            method_name(m.solution.method).to_string()
        });
    FuncRegistration::new("global")
        .with_comments(["/// The global solution the local pass shaded from."])
        .with_params_info(["GlobalSolution"])
        .register_into_engine(engine, |m: &mut LocalHandle| m.global.clone());
    FuncRegistration::new("discontinuities")
        .with_comments(["/// The discontinuity set that constrained the mesh (() when none)."])
        .with_params_info(["DiscontinuitySet"])
        .register_into_engine(engine, |m: &mut LocalHandle| -> Dynamic {
            match m.mode {
                MeshDiscontinuities::None => Dynamic::UNIT,
                _ => m
                    .discontinuities
                    .clone()
                    .map_or(Dynamic::UNIT, Dynamic::from),
            }
        });
    FuncRegistration::new("scene")
        .with_comments(["/// The scene (a snapshot) the solution was computed for."])
        .with_params_info(["Scene"])
        .register_into_engine(engine, |m: &mut LocalHandle| {
            super::SceneHandle::new((*m.global.scene).clone())
        });
}
