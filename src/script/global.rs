//! Bindings for the `global` stage (see API.md): `global_pass(s, #{...})`
//! and the queries of a [`GlobalHandle`]. Registered by
//! [`super::create_engine`].
//!
//! The handle keeps the scene snapshot, the tracer built over it and the
//! discontinuity set used, so the local pass and rendering reuse them
//! instead of rebuilding the BVH.

use super::ScriptContext;
use super::convert::{RhaiResult, color_to_array, point_to_array, runtime_error, to_point};
use super::disc::{DiscHandle, polygon_id, read_sources, run_locate};
use super::lib_error;
use super::options::Options;
use crate::disc::{DiscontinuityOptions, DiscontinuitySet, Order};
use crate::formfactor::MAX_VISIBILITY_RAYS;
use crate::global::{Accuracy, GlobalOptions, GlobalSolution, Subdivision, global_pass};
use crate::scene::Scene;
use crate::trace::Tracer;
use rhai::{Array, Dynamic, Engine, FuncRegistration, Map};
use std::sync::Arc;

/// A global solution with the scene, tracer and discontinuities it was
/// computed from.
#[derive(Clone, Debug)]
pub struct GlobalHandle {
    /// The scene snapshot.
    pub scene: Arc<Scene>,
    /// The tracer over that scene (shared with later stages).
    pub tracer: Arc<Tracer>,
    /// The discontinuity set the hierarchy was built with, if any.
    pub discontinuities: Option<DiscHandle>,
    /// The solution.
    pub solution: Arc<GlobalSolution>,
}

/// The valid keys of `global_pass`'s options.
pub const GLOBAL_KEYS: &[&str] = &[
    "accuracy",
    "tolerance",
    "min_area",
    "subdivision",
    "discontinuities",
    "sources",
    "cull_threshold",
    "visibility_rays",
    "max_nodes",
    "max_links",
    "max_iterations",
];

/// What the `discontinuities` option asks for.
pub enum DiscChoice {
    /// No segments.
    None,
    /// Locate these orders from the primary sources.
    Locate(Vec<Order>),
    /// A set located earlier.
    Given(DiscHandle),
}

/// Reads the `discontinuities` option: a set, `"none"`, `"d0"` or `"all"`;
/// `default` when absent.
pub fn read_disc_choice(o: &Options, call: &str, default: DiscChoice) -> RhaiResult<DiscChoice> {
    let Some(v) = o.dynamic("discontinuities") else {
        return Ok(default);
    };
    if let Some(d) = v.read_lock::<DiscHandle>() {
        return Ok(DiscChoice::Given(d.clone()));
    }
    let all = vec![Order::D0, Order::D1, Order::D2];
    match o
        .choice("discontinuities", &["none", "d0", "all"])
        .map_err(|_| {
            runtime_error(format!(
                "{call}: expected a discontinuity set or one of \"none\", \"d0\", \"all\" for `discontinuities`, got {}",
                super::convert::type_of(&v)
            ))
        })?
        .as_deref()
    {
        Some("none") => Ok(DiscChoice::None),
        Some("d0") => Ok(DiscChoice::Locate(vec![Order::D0])),
        _ => Ok(DiscChoice::Locate(all)),
    }
}

/// Resolves a [`DiscChoice`] for `scene` (locating when asked); a given set
/// must have been located on a scene with the same polygons.
pub fn resolve_disc(
    ctx: &ScriptContext,
    call: &str,
    choice: DiscChoice,
    scene: &Arc<Scene>,
    tracer: &Arc<Tracer>,
    sources: Option<Vec<usize>>,
) -> RhaiResult<Option<DiscHandle>> {
    match choice {
        DiscChoice::None => Ok(None),
        DiscChoice::Given(d) => {
            if !Arc::ptr_eq(&d.scene, scene) && d.scene.polygons != scene.polygons {
                return Err(runtime_error(format!(
                    "{call}: the discontinuity set was located on another scene ({} polygons, this one has {}); locate it on this scene",
                    d.scene.polygon_count(),
                    scene.polygon_count()
                )));
            }
            Ok(Some(d))
        }
        DiscChoice::Locate(orders) => {
            let opts = DiscontinuityOptions {
                sources,
                orders,
                ..Default::default()
            };
            run_locate(ctx, call, scene.clone(), tracer.clone(), &opts).map(Some)
        }
    }
}

fn read_count(o: &Options, key: &str, call: &str) -> RhaiResult<Option<usize>> {
    match o.int(key)? {
        None => Ok(None),
        Some(x) if x > 0 => Ok(Some(x as usize)),
        Some(x) => Err(runtime_error(format!(
            "{call}: expected a positive integer for `{key}`, got {x}"
        ))),
    }
}

/// Reads the global options (keys of [`GLOBAL_KEYS`]) from `o`.
pub fn read_global_options(o: &Options, call: &str, n: usize) -> RhaiResult<GlobalOptions> {
    let mut g = GlobalOptions::default();
    if let Some(a) = o.choice("accuracy", &["low", "medium", "high"])? {
        g.accuracy = Accuracy::parse(&a).unwrap_or_default();
    }
    g.tolerance = o.positive("tolerance")?;
    if let Some(a) = o.number("min_area")? {
        if !(a >= 0.0 && a.is_finite()) {
            return Err(runtime_error(format!(
                "{call}: expected a finite number ≥ 0 for `min_area`, got {a}"
            )));
        }
        g.min_area = Some(a);
    }
    if let Some(s) = o.choice("subdivision", &["discontinuity", "regular"])? {
        g.subdivision = if s == "regular" {
            Subdivision::Regular
        } else {
            Subdivision::Discontinuity
        };
    }
    g.linking.primary_sources = read_sources(o, call, "sources", n)?;
    if let Some(c) = o.number("cull_threshold")? {
        if !(c >= 0.0 && c.is_finite()) {
            return Err(runtime_error(format!(
                "{call}: expected a finite number ≥ 0 for `cull_threshold`, got {c}"
            )));
        }
        g.linking.cull_threshold = c;
    }
    if let Some(r) = read_count(o, "visibility_rays", call)? {
        let r = u32::try_from(r)
            .ok()
            .filter(|&r| r <= MAX_VISIBILITY_RAYS)
            .ok_or_else(|| {
                runtime_error(format!(
                    "{call}: expected 1 to {MAX_VISIBILITY_RAYS} for `visibility_rays`, got {r}"
                ))
            })?;
        g.visibility_rays = r;
        g.linking.visibility_rays = r;
    }
    if let Some(x) = read_count(o, "max_nodes", call)? {
        g.max_nodes = x;
    }
    if let Some(x) = read_count(o, "max_links", call)? {
        g.max_links = x;
    }
    if let Some(x) = read_count(o, "max_iterations", call)? {
        g.max_iterations = x;
    }
    Ok(g)
}

/// Runs the global pass on `scene` with the options in `o` (see
/// [`GLOBAL_KEYS`]); used by `global_pass` and `solve`. A scene with
/// coincident overlapping polygons gets a warning on standard error
/// ([`super::scene::coincident_warning`], [`ScriptContext::warn`]).
pub fn run_global(
    ctx: &ScriptContext,
    call: &str,
    scene: Arc<Scene>,
    o: &Options,
) -> RhaiResult<GlobalHandle> {
    let opts = read_global_options(o, call, scene.polygon_count())?;
    // Z-fighting pairs double the light on their overlap: worth a warning
    // before the solve, not an error (the solution is still usable).
    if !ctx.quiet()
        && let Some(w) = super::scene::coincident_warning(&scene, ctx.control())
            .map_err(|_| super::cancelled())?
    {
        ctx.warn(&w);
    }
    // Not an error (lights may come later in a sweep), but nothing to see.
    if !ctx.quiet() && scene.emitters().is_empty() {
        ctx.warn(
            "the scene has no emitter, so every radiosity and pixel is 0; give a polygon a material with `emission` (see s.emitters())",
        );
    }
    // Without discontinuity subdivision, segments would only cost time.
    let default = match opts.subdivision {
        Subdivision::Regular => DiscChoice::None,
        Subdivision::Discontinuity => DiscChoice::Locate(vec![Order::D0, Order::D1, Order::D2]),
    };
    let choice = read_disc_choice(o, call, default)?;
    let tracer = match &choice {
        DiscChoice::Given(d) if Arc::ptr_eq(&d.scene, &scene) => d.tracer.clone(),
        _ => Arc::new(Tracer::build(&scene, ctx.control()).map_err(|e| lib_error(call, e))?),
    };
    let disc = resolve_disc(
        ctx,
        call,
        choice,
        &scene,
        &tracer,
        opts.linking.primary_sources.clone(),
    )?;
    let set: Option<&DiscontinuitySet> = disc.as_ref().map(|d| d.set.as_ref());
    let solution =
        global_pass(&scene, &tracer, set, &opts, ctx.control()).map_err(|e| lib_error(call, e))?;
    Ok(GlobalHandle {
        scene,
        tracer,
        discontinuities: disc,
        solution: Arc::new(solution),
    })
}

fn stats(g: &GlobalHandle) -> Map {
    let s = &g.solution.stats;
    let int = |x: usize| Dynamic::from_int(x as i64);
    let mut m = Map::new();
    m.insert("input_polygons".into(), int(s.input_polygons));
    m.insert(
        "discontinuity_segments".into(),
        int(s.discontinuity_segments),
    );
    m.insert("initial_links".into(), int(s.initial_links));
    m.insert("links_after_culling".into(), int(s.links_after_culling));
    m.insert("total_links".into(), int(s.total_links));
    m.insert("total_nodes".into(), int(s.total_nodes));
    m.insert("leaf_nodes".into(), int(s.leaf_nodes));
    m.insert("average_depth".into(), Dynamic::from_float(s.average_depth));
    m.insert("iterations".into(), int(s.refinement_iterations));
    m.insert("solve_sweeps".into(), int(s.solve_sweeps));
    m.insert(
        "row_rays".into(),
        Dynamic::from_int(i64::try_from(s.row_rays).unwrap_or(i64::MAX)),
    );
    m.insert("final_change".into(), Dynamic::from_float(s.final_change));
    m.insert("converged".into(), Dynamic::from_bool(s.converged));
    m.insert(
        "tolerance".into(),
        Dynamic::from_float(g.solution.tolerance),
    );
    m.insert("epsilon".into(), Dynamic::from_float(g.solution.epsilon));
    m.insert("min_area".into(), Dynamic::from_float(g.solution.min_area));
    let disc_seconds = g
        .discontinuities
        .as_ref()
        .map_or(0.0, |d| d.set.stats.seconds);
    let mut secs = Map::new();
    secs.insert("discontinuities".into(), Dynamic::from_float(disc_seconds));
    secs.insert("linking".into(), Dynamic::from_float(s.seconds_linking));
    secs.insert("setup".into(), Dynamic::from_float(s.seconds_setup));
    secs.insert("refine".into(), Dynamic::from_float(s.seconds_refine));
    secs.insert("solve".into(), Dynamic::from_float(s.seconds_solve));
    secs.insert("total".into(), Dynamic::from_float(s.seconds_total));
    m.insert("seconds".into(), Dynamic::from_map(secs));
    m.insert("node_bytes".into(), int(s.node_bytes));
    m.insert("link_bytes".into(), int(s.link_bytes));
    m.insert("memory_bytes".into(), int(s.node_bytes + s.link_bytes));
    m
}

fn radiosity(g: &GlobalHandle, id: i64, p: Dynamic) -> RhaiResult<Array> {
    let id = polygon_id("radiosity", id, g.scene.polygon_count())?;
    let p = to_point(&p, "point")?;
    g.solution
        .radiosity(id, p)
        .map(color_to_array)
        .ok_or_else(|| {
            runtime_error(format!(
                "radiosity: the point {p} is not on polygon {id} (project it onto the polygon's plane inside its outline)"
            ))
        })
}

fn leaves(g: &GlobalHandle, id: i64) -> RhaiResult<Array> {
    let id = polygon_id("leaves", id, g.scene.polygon_count())?;
    Ok(g.solution
        .leaves(id)
        .into_iter()
        .map(|(outline, b)| {
            let mut m = Map::new();
            let pts: Array = outline
                .into_iter()
                .map(|p| Dynamic::from_array(point_to_array(p)))
                .collect();
            m.insert("outline".into(), Dynamic::from_array(pts));
            m.insert("radiosity".into(), Dynamic::from_array(color_to_array(b)));
            Dynamic::from_map(m)
        })
        .collect())
}

/// Registers the `global` stage's types and functions.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    engine
        .register_type_with_name::<GlobalHandle>("GlobalSolution")
        .register_fn("to_string", |g: &mut GlobalHandle| summary(g))
        .register_fn("to_debug", |g: &mut GlobalHandle| summary(g));
    let c = ctx.clone();
    FuncRegistration::new("global_pass")
        .with_comments([
            "/// Hierarchical radiosity with discontinuity subdivision: `global_pass(s, #{ accuracy: \"low\"/\"medium\"/\"high\", tolerance, min_area, subdivision: \"discontinuity\"/\"regular\", discontinuities: set or \"none\"/\"d0\"/\"all\", sources, cull_threshold, visibility_rays, max_nodes, max_links, max_iterations })`; every key optional. Without `discontinuities`, all orders are located from the primary sources (none for regular subdivision). Warns on stderr (once, not with `-q`) about coincident overlapping polygons (see `s.coincident_pairs()`) and about a scene with no emitter.",
        ])
        .with_params_info(["s: Scene", "options: Map", "GlobalSolution"])
        .register_into_engine(
            engine,
            move |s: &mut super::SceneHandle, map: Map| -> RhaiResult<GlobalHandle> {
                let o = Options::new("global_pass", map, GLOBAL_KEYS)?;
                run_global(&c, "global_pass", s.stacked_snapshot(c.control())?, &o)
            },
        );
    let c = ctx.clone();
    FuncRegistration::new("global_pass")
        .with_comments(["/// The global pass with default (medium) accuracy."])
        .with_params_info(["s: Scene", "GlobalSolution"])
        .register_into_engine(
            engine,
            move |s: &mut super::SceneHandle| -> RhaiResult<GlobalHandle> {
                run_global(
                    &c,
                    "global_pass",
                    s.stacked_snapshot(c.control())?,
                    &Options::empty("global_pass"),
                )
            },
        );
    FuncRegistration::new("radiosity")
        .with_comments(["/// Radiosity [r,g,b] of the leaf holding `point` on polygon `id` (averaged across a leaf boundary)."])
        .with_params_info(["id: i64", "point: Vec3", "Array"])
        .register_into_engine(engine, |g: &mut GlobalHandle, id: i64, p: Dynamic| {
            radiosity(g, id, p)
        });
    FuncRegistration::new("average_radiosity")
        .with_comments(["/// Area-weighted average radiosity [r,g,b] of polygon `id`."])
        .with_params_info(["id: i64", "Array"])
        .register_into_engine(
            engine,
            |g: &mut GlobalHandle, id: i64| -> RhaiResult<Array> {
                let id = polygon_id("average_radiosity", id, g.scene.polygon_count())?;
                g.solution
                    .average_radiosity(id)
                    .map(color_to_array)
                    .ok_or_else(|| {
                        runtime_error(format!("average_radiosity: no tree for polygon {id}"))
                    })
            },
        );
    FuncRegistration::new("leaves")
        .with_comments([
            "/// Leaves of polygon `id`: array of `#{ outline: [points], radiosity: [r,g,b] }`.",
        ])
        .with_params_info(["id: i64", "Array"])
        .register_into_engine(engine, |g: &mut GlobalHandle, id: i64| leaves(g, id));
    FuncRegistration::new("stats")
        .with_comments([
            "/// Statistics named as in the paper's tables: `#{ input_polygons, discontinuity_segments, initial_links, links_after_culling, total_links, total_nodes, leaf_nodes, average_depth, iterations, solve_sweeps, row_rays, final_change, converged, tolerance, epsilon, min_area, seconds: #{ discontinuities, linking, setup, refine, solve, total }, node_bytes, link_bytes, memory_bytes }`.",
        ])
        .with_params_info(["Map"])
        .register_into_engine(engine, |g: &mut GlobalHandle| stats(g));
    FuncRegistration::new("discontinuities")
        .with_comments(["/// The discontinuity set the hierarchy was built with (() when none)."])
        .with_params_info(["DiscontinuitySet"])
        .register_into_engine(engine, |g: &mut GlobalHandle| -> Dynamic {
            g.discontinuities
                .clone()
                .map_or(Dynamic::UNIT, Dynamic::from)
        });
    FuncRegistration::new("scene")
        .with_comments(["/// The scene (a snapshot) the solution was computed for."])
        .with_params_info(["Scene"])
        .register_into_engine(engine, |g: &mut GlobalHandle| {
            super::SceneHandle::new((*g.scene).clone())
        });
}

fn summary(g: &GlobalHandle) -> String {
    let s = &g.solution.stats;
    format!(
        "global_solution({} polygons, {} leaves, {} links)",
        s.input_polygons, s.leaf_nodes, s.total_links
    )
}
