//! Bindings for the `disc` stage (see API.md): `discontinuities(s, #{...})`
//! and the queries of a [`DiscHandle`]. Registered by
//! [`super::create_engine`].
//!
//! A set keeps the scene snapshot and tracer it was located on, so
//! `global_pass(s, #{ discontinuities: d })` reuses the tracer and can
//! refuse a set made for another scene.

use super::ScriptContext;
use super::convert::{RhaiResult, point_to_array, runtime_error};
use super::lib_error;
use super::options::Options;
use crate::disc::{DiscontinuityOptions, DiscontinuitySet, Order, locate};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;
use rhai::{Array, Dynamic, Engine, FuncRegistration, Map};
use std::sync::Arc;

/// A located discontinuity set with the scene and tracer it belongs to.
#[derive(Clone, Debug)]
pub struct DiscHandle {
    /// The scene snapshot the set was located on.
    pub scene: Arc<Scene>,
    /// The tracer over that scene.
    pub tracer: Arc<Tracer>,
    /// The segments.
    pub set: Arc<DiscontinuitySet>,
}

/// The error for a polygon id outside the scene: names the id and the
/// valid range.
pub fn bad_polygon(call: &str, id: i64, count: usize) -> Box<rhai::EvalAltResult> {
    if count == 0 {
        runtime_error(format!("{call}: no polygon {id}; the scene is empty"))
    } else {
        runtime_error(format!(
            "{call}: no polygon {id}; valid ids are 0..={} ({count} polygons)",
            count - 1
        ))
    }
}

/// A polygon id checked against a scene of `count` polygons.
pub fn polygon_id(call: &str, id: i64, count: usize) -> RhaiResult<PolygonId> {
    match usize::try_from(id) {
        Ok(i) if i < count => Ok(i),
        _ => Err(bad_polygon(call, id, count)),
    }
}

/// Reads `"D0"`/`"D1"`/`"D2"` (any case).
fn parse_order(call: &str, v: &Dynamic) -> RhaiResult<Order> {
    v.clone()
        .into_string()
        .ok()
        .and_then(|s| Order::parse(&s))
        .ok_or_else(|| {
            runtime_error(format!(
                "{call}: expected an order \"D0\", \"D1\" or \"D2\", got {v}"
            ))
        })
}

/// The primary sources of option `key`: `"emitters"` (None) or an array of
/// ids.
pub fn read_sources(
    o: &Options,
    call: &str,
    key: &str,
    n: usize,
) -> RhaiResult<Option<Vec<PolygonId>>> {
    let Some(v) = o.dynamic(key) else {
        return Ok(None);
    };
    if let Ok(s) = v.clone().into_string() {
        return if s == "emitters" {
            Ok(None)
        } else {
            Err(runtime_error(format!(
                "{call}: `{key}` is \"{s}\"; expected \"emitters\" or an array of polygon ids"
            )))
        };
    }
    let a = o.array(key)?.unwrap_or_default();
    a.iter()
        .map(|x| {
            let id = x.as_int().map_err(|_| {
                runtime_error(format!(
                    "{call}: `{key}` must hold polygon ids (integers), got {}",
                    super::convert::type_of(x)
                ))
            })?;
            polygon_id(call, id, n)
        })
        .collect::<RhaiResult<Vec<_>>>()
        .map(Some)
}

/// Locates the discontinuities of `scene` for `options`.
pub fn run_locate(
    ctx: &ScriptContext,
    call: &str,
    scene: Arc<Scene>,
    tracer: Arc<Tracer>,
    options: &DiscontinuityOptions,
) -> RhaiResult<DiscHandle> {
    let set = locate(&scene, &tracer, options, ctx.control()).map_err(|e| lib_error(call, e))?;
    Ok(DiscHandle {
        scene,
        tracer,
        set: Arc::new(set),
    })
}

fn discontinuities(
    ctx: &ScriptContext,
    s: &super::SceneHandle,
    map: Map,
) -> RhaiResult<DiscHandle> {
    let call = "discontinuities";
    let o = Options::new(
        call,
        map,
        &["sources", "orders", "length_tolerance", "max_wedges"],
    )?;
    let scene = s.stacked_snapshot(ctx.control())?;
    let mut opts = DiscontinuityOptions {
        sources: read_sources(&o, call, "sources", scene.polygon_count())?,
        ..Default::default()
    };
    if let Some(a) = o.array("orders")? {
        opts.orders = a
            .iter()
            .map(|v| parse_order(call, v))
            .collect::<RhaiResult<_>>()?;
    }
    if let Some(t) = o.positive("length_tolerance")? {
        opts.length_tolerance = t;
    }
    if let Some(w) = o.int("max_wedges")? {
        opts.max_wedges = usize::try_from(w).ok().filter(|&w| w > 0).ok_or_else(|| {
            runtime_error(format!(
                "{call}: expected a positive integer for `max_wedges`, got {w}"
            ))
        })?;
    }
    let tracer = Arc::new(Tracer::build(&scene, ctx.control()).map_err(|e| lib_error(call, e))?);
    run_locate(ctx, call, scene, tracer, &opts)
}

fn segments(d: &DiscHandle, id: i64) -> RhaiResult<Array> {
    let n = d.scene.polygon_count();
    let id = polygon_id("segments", id, n)?;
    let frame = d.scene.polygons[id].frame;
    Ok(d.set
        .segments(id)
        .iter()
        .map(|s| {
            let mut m = Map::new();
            m.insert(
                "a".into(),
                Dynamic::from_array(point_to_array(frame.to_world(s.a))),
            );
            m.insert(
                "b".into(),
                Dynamic::from_array(point_to_array(frame.to_world(s.b))),
            );
            m.insert("order".into(), s.order.name().into());
            m.insert("source".into(), Dynamic::from_int(s.source as i64));
            m.insert("occluder".into(), Dynamic::from_int(s.occluder as i64));
            m.insert("length".into(), Dynamic::from_float(s.length()));
            Dynamic::from_map(m)
        })
        .collect())
}

fn stats(d: &DiscHandle) -> Map {
    let s = &d.set.stats;
    let mut m = Map::new();
    let int = |x: usize| Dynamic::from_int(x as i64);
    m.insert("input_polygons".into(), int(d.scene.polygon_count()));
    m.insert("sources".into(), int(d.set.sources.len()));
    m.insert("discontinuity_segments".into(), int(d.set.count()));
    for o in [Order::D0, Order::D1, Order::D2] {
        m.insert(
            format!("{}_segments", o.name()).into(),
            int(d.set.count_order(o)),
        );
    }
    m.insert("wedges_tried".into(), int(s.wedges_tried));
    m.insert("wedges_valid".into(), int(s.wedges_valid));
    m.insert("segments_raw".into(), int(s.segments_raw));
    m.insert("seconds".into(), Dynamic::from_float(s.seconds));
    let bytes: usize = d
        .set
        .per_polygon
        .iter()
        .map(|v| v.capacity() * std::mem::size_of::<crate::disc::Segment>())
        .sum();
    m.insert("memory_bytes".into(), int(bytes));
    m
}

/// Registers the `disc` stage's types and functions.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    engine
        .register_type_with_name::<DiscHandle>("DiscontinuitySet")
        .register_fn("to_string", |d: &mut DiscHandle| summary(d))
        .register_fn("to_debug", |d: &mut DiscHandle| summary(d));
    let c = ctx.clone();
    FuncRegistration::new("discontinuities")
        .with_comments([
            "/// Locates discontinuities: `discontinuities(s, #{ sources: \"emitters\" or [ids], orders: [\"D0\",\"D1\",\"D2\"], length_tolerance, max_wedges })`; every key optional.",
        ])
        .with_params_info(["s: Scene", "options: Map", "DiscontinuitySet"])
        .register_into_engine(
            engine,
            move |s: &mut super::SceneHandle, map: Map| discontinuities(&c, s, map),
        );
    let c = ctx.clone();
    FuncRegistration::new("discontinuities")
        .with_comments(["/// Discontinuities of every order from the scene's emitters."])
        .with_params_info(["s: Scene", "DiscontinuitySet"])
        .register_into_engine(engine, move |s: &mut super::SceneHandle| {
            discontinuities(&c, s, Map::new())
        });
    FuncRegistration::new("count")
        .with_comments(["/// Number of segments."])
        .with_params_info(["i64"])
        .register_into_engine(engine, |d: &mut DiscHandle| d.set.count() as i64);
    FuncRegistration::new("count")
        .with_comments(["/// Number of segments of one order: `d.count(\"D1\")`."])
        .with_params_info(["order: &str", "i64"])
        .register_into_engine(
            engine,
            |d: &mut DiscHandle, order: &str| -> RhaiResult<i64> {
                let o = parse_order("count", &Dynamic::from(order.to_string()))?;
                Ok(d.set.count_order(o) as i64)
            },
        );
    FuncRegistration::new("segments")
        .with_comments([
            "/// Segments on polygon `id`: `#{ a, b, order, source, occluder, length }`, ends in world coordinates.",
        ])
        .with_params_info(["id: i64", "Array"])
        .register_into_engine(engine, |d: &mut DiscHandle, id: i64| segments(d, id));
    FuncRegistration::new("sources")
        .with_comments(["/// The primary sources used."])
        .with_params_info(["Array"])
        .register_into_engine(engine, |d: &mut DiscHandle| -> Array {
            d.set
                .sources
                .iter()
                .map(|&i| Dynamic::from_int(i as i64))
                .collect()
        });
    FuncRegistration::new("stats")
        .with_comments([
            "/// `#{ input_polygons, sources, discontinuity_segments, D0_segments, D1_segments, D2_segments, wedges_tried, wedges_valid, segments_raw, seconds, memory_bytes }`.",
        ])
        .with_params_info(["Map"])
        .register_into_engine(engine, |d: &mut DiscHandle| stats(d));
}

fn summary(d: &DiscHandle) -> String {
    format!(
        "discontinuities({} segments: D0 {}, D1 {}, D2 {})",
        d.set.count(),
        d.set.count_order(Order::D0),
        d.set.count_order(Order::D1),
        d.set.count_order(Order::D2)
    )
}
