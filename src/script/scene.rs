//! Scene bindings: `vec3`, `material`, `scene`, `load_obj` and the scene
//! builders and queries (see API.md).
//!
//! A scene is a [`SceneHandle`]: a shared, copy-on-write handle, so
//! `let s = scene(); s.add_box(...)` and stdlib helpers such as
//! `shapes::table(s, ...)` mutate the one scene, while stages take cheap
//! immutable snapshots ([`SceneHandle::snapshot`]).

use super::ScriptContext;
use super::convert::{
    RhaiResult, color_to_array, point_to_array, runtime_error, to_color, to_index, to_number,
    to_point, to_points,
};
use super::options::Options;
use crate::control::{Cancelled, Control};
use crate::geom::DVec3;
use crate::scene::{Material, PolygonId, Scene, SceneError};
use rhai::{Array, Dynamic, Engine, FuncRegistration, Map};
use std::sync::{Arc, RwLock};

/// A scene shared between script variables (clones alias the same scene).
#[derive(Clone, Default, Debug)]
pub struct SceneHandle(Arc<RwLock<Arc<Scene>>>);

impl SceneHandle {
    /// Wraps a scene.
    pub fn new(mut scene: Scene) -> SceneHandle {
        scene.mark_edited();
        SceneHandle(Arc::new(RwLock::new(Arc::new(scene))))
    }

    /// The scene as it is now; later edits do not change the snapshot
    /// (they copy the scene first if a snapshot is still alive).
    pub fn snapshot(&self) -> Arc<Scene> {
        self.0.read().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// [`SceneHandle::snapshot`] with the coincident polygons stacked
    /// first ([`Scene::stack_coincident`]: the later of a pair lies on the
    /// earlier), as every stage takes it. Only stages pay for the search
    /// (once after any edits), so a script that queries as it builds stays
    /// linear. Cancelled, it stops the run (exit code 130, or back to the
    /// prompt) and leaves the scene pending ([`Scene::stack_coincident_with`]).
    pub fn stacked_snapshot(&self, control: &Control) -> RhaiResult<Arc<Scene>> {
        {
            let guard = self.0.read().unwrap_or_else(|e| e.into_inner());
            if !guard.stack_pending() {
                return Ok(guard.clone());
            }
        }
        let mut guard = self.0.write().unwrap_or_else(|e| e.into_inner());
        if guard.stack_pending() {
            Arc::make_mut(&mut guard)
                .stack_coincident_with(control)
                .map_err(|_| super::cancelled())?;
        }
        Ok(guard.clone())
    }

    /// Applies `f` to the scene.
    pub fn modify<R>(&self, f: impl FnOnce(&mut Scene) -> R) -> R {
        let mut guard = self.0.write().unwrap_or_else(|e| e.into_inner());
        let scene = Arc::make_mut(&mut guard);
        scene.mark_edited();
        f(scene)
    }

    /// True when both handles refer to the same scene.
    pub fn same(&self, other: &SceneHandle) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// A material argument: a `material(...)` value or an option map.
fn to_material(v: &Dynamic, call: &str) -> RhaiResult<Material> {
    if let Some(m) = v.read_lock::<Material>() {
        return Ok(*m);
    }
    if let Some(map) = v.read_lock::<Map>() {
        return material_from_map(map.clone(), call);
    }
    Err(runtime_error(format!(
        "{call}: expected a material (material(#{{ reflectance: [r,g,b] }}) or a map) for `mat`, got {}",
        super::convert::type_of(v)
    )))
}

fn material_from_map(map: Map, call: &str) -> RhaiResult<Material> {
    let o = Options::new(call, map, &["reflectance", "emission"])?;
    let m = Material {
        reflectance: o.color("reflectance")?.unwrap_or_default(),
        emission: o.color("emission")?.unwrap_or_default(),
    };
    m.validate().map_err(|e| scene_err(call, e))?;
    Ok(m)
}

fn scene_err(call: &str, e: SceneError) -> Box<rhai::EvalAltResult> {
    runtime_error(format!("{call}: {e}"))
}

fn ids(v: Vec<PolygonId>) -> Array {
    v.into_iter().map(|i| Dynamic::from_int(i as i64)).collect()
}

fn polygon_info(s: &Scene, id: usize) -> RhaiResult<Map> {
    let p = s.polygons.get(id).ok_or_else(|| {
        runtime_error(format!(
            "polygon: no polygon {id}; the scene has {} (ids 0..{})",
            s.polygons.len(),
            s.polygons.len().saturating_sub(1)
        ))
    })?;
    let mut m = Map::new();
    m.insert("id".into(), Dynamic::from_int(id as i64));
    m.insert(
        "vertices".into(),
        Dynamic::from_array(
            p.vertices
                .iter()
                .map(|&v| Dynamic::from_array(point_to_array(v)))
                .collect(),
        ),
    );
    m.insert(
        "normal".into(),
        Dynamic::from_array(point_to_array(p.normal())),
    );
    m.insert(
        "centroid".into(),
        Dynamic::from_array(point_to_array(p.centroid)),
    );
    m.insert("area".into(), Dynamic::from_float(p.area));
    m.insert(
        "reflectance".into(),
        Dynamic::from_array(color_to_array(p.material.reflectance)),
    );
    m.insert(
        "emission".into(),
        Dynamic::from_array(color_to_array(p.material.emission)),
    );
    Ok(m)
}

fn bounds_map(s: &Scene) -> Map {
    let b = s.bounds();
    let mut m = Map::new();
    if b.is_empty() {
        m.insert("min".into(), Dynamic::UNIT);
        m.insert("max".into(), Dynamic::UNIT);
        m.insert("size".into(), Dynamic::from_float(0.0));
    } else {
        m.insert("min".into(), Dynamic::from_array(point_to_array(b.min)));
        m.insert("max".into(), Dynamic::from_array(point_to_array(b.max)));
        m.insert("size".into(), Dynamic::from_float(b.diagonal()));
    }
    m
}

fn fmt_num(x: f64) -> String {
    if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

/// Registers the scene types and functions.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    register_vec3(engine);
    register_material(engine);
    register_scene(engine, ctx);
}

fn register_vec3(engine: &mut Engine) {
    engine
        .register_type_with_name::<DVec3>("Vec3")
        .register_get("x", |v: &mut DVec3| v.x)
        .register_get("y", |v: &mut DVec3| v.y)
        .register_get("z", |v: &mut DVec3| v.z)
        .register_fn("+", |a: DVec3, b: DVec3| a + b)
        .register_fn("-", |a: DVec3, b: DVec3| a - b)
        .register_fn("-", |a: DVec3| -a)
        .register_fn("*", |a: DVec3, k: f64| a * k)
        .register_fn("*", |k: f64, a: DVec3| a * k)
        .register_fn("*", |a: DVec3, k: i64| a * k as f64)
        .register_fn("*", |k: i64, a: DVec3| a * k as f64)
        .register_fn("/", |a: DVec3, k: f64| a / k)
        .register_fn("/", |a: DVec3, k: i64| a / k as f64)
        .register_fn("==", |a: DVec3, b: DVec3| a == b)
        .register_fn("!=", |a: DVec3, b: DVec3| a != b)
        .register_fn("to_string", |v: &mut DVec3| {
            format!("vec3({}, {}, {})", fmt_num(v.x), fmt_num(v.y), fmt_num(v.z))
        })
        .register_fn("to_debug", |v: &mut DVec3| {
            format!("vec3({}, {}, {})", fmt_num(v.x), fmt_num(v.y), fmt_num(v.z))
        });
    FuncRegistration::new("vec3")
        .with_comments(["/// A point or vector: `vec3(1, 2.5, 0)`. Arrays `[x, y, z]` are accepted wherever a point is."])
        .with_params_info(["x: f64", "y: f64", "z: f64", "Vec3"])
        .register_into_engine(engine, |x: Dynamic, y: Dynamic, z: Dynamic| -> RhaiResult<DVec3> {
            let n = |v: &Dynamic, w| super::convert::number(v, w);
            Ok(DVec3::new(n(&x, "x")?, n(&y, "y")?, n(&z, "z")?))
        });
    FuncRegistration::new("vec3")
        .with_comments(["/// A point from an array: `vec3([1, 2, 3])`."])
        .with_params_info(["xyz: Array", "Vec3"])
        .register_into_engine(engine, |a: Array| -> RhaiResult<DVec3> {
            to_point(&Dynamic::from_array(a), "vec3")
        });
    FuncRegistration::new("dot")
        .with_comments(["/// Dot product of two vectors."])
        .register_into_engine(engine, |a: Dynamic, b: Dynamic| -> RhaiResult<f64> {
            Ok(to_point(&a, "a")?.dot(to_point(&b, "b")?))
        });
    FuncRegistration::new("cross")
        .with_comments(["/// Cross product of two vectors."])
        .register_into_engine(engine, |a: Dynamic, b: Dynamic| -> RhaiResult<DVec3> {
            Ok(to_point(&a, "a")?.cross(to_point(&b, "b")?))
        });
    FuncRegistration::new("length")
        .with_comments(["/// Euclidean length of a vector."])
        .register_into_engine(engine, |a: &mut DVec3| a.length());
    FuncRegistration::new("normalize")
        .with_comments(["/// The unit vector in the direction of a vector."])
        .register_into_engine(engine, |a: &mut DVec3| -> RhaiResult<DVec3> {
            a.try_normalize()
                .ok_or_else(|| runtime_error("normalize: the vector has zero or non-finite length"))
        });
    FuncRegistration::new("to_array")
        .with_comments(["/// `[x, y, z]`."])
        .register_into_engine(engine, |a: &mut DVec3| point_to_array(*a));
}

fn register_material(engine: &mut Engine) {
    engine
        .register_type_with_name::<Material>("Material")
        .register_get("reflectance", |m: &mut Material| {
            color_to_array(m.reflectance)
        })
        .register_get("emission", |m: &mut Material| color_to_array(m.emission))
        .register_fn("to_string", |m: &mut Material| {
            format!(
                "material(reflectance: {:?}, emission: {:?})",
                m.reflectance.0, m.emission.0
            )
        })
        .register_fn("to_debug", |m: &mut Material| format!("{m:?}"));
    FuncRegistration::new("material")
        .with_comments(["/// A diffuse material: `material(#{ reflectance: [0.7, 0.7, 0.7], emission: [0, 0, 0] })`; missing keys are 0, reflectance in [0, 1), emission (exitance, W/m²) ≥ 0."])
        .with_params_info(["options: Map", "Material"])
        .register_into_engine(engine, |map: Map| material_from_map(map, "material"));
    FuncRegistration::new("diffuse")
        .with_comments([
            "/// A non-emitting material of reflectance `[r, g, b]` (or a grey number).",
        ])
        .with_params_info(["reflectance", "Material"])
        .register_into_engine(engine, |r: Dynamic| -> RhaiResult<Material> {
            let m = Material::diffuse(to_color(&r, "reflectance")?);
            m.validate().map_err(|e| scene_err("diffuse", e))?;
            Ok(m)
        });
    FuncRegistration::new("emitter")
        .with_comments(["/// A black emitter of exitance `[r, g, b]` W/m² (or a grey number)."])
        .with_params_info(["emission", "Material"])
        .register_into_engine(engine, |e: Dynamic| -> RhaiResult<Material> {
            let m = Material::emitter(to_color(&e, "emission")?);
            m.validate().map_err(|e| scene_err("emitter", e))?;
            Ok(m)
        });
}

fn register_scene(engine: &mut Engine, ctx: &ScriptContext) {
    engine
        .register_type_with_name::<SceneHandle>("Scene")
        .register_fn("to_string", |s: &mut SceneHandle| {
            scene_summary(&s.snapshot())
        })
        .register_fn("to_debug", |s: &mut SceneHandle| {
            scene_summary(&s.snapshot())
        });
    FuncRegistration::new("scene")
        .with_comments([
            "/// An empty scene. Scenes are shared handles: `let t = s;` names the same scene.",
        ])
        .with_params_info(["Scene"])
        .register_into_engine(engine, SceneHandle::default);
    let c = ctx.clone();
    FuncRegistration::new("load_obj")
        .with_comments(["/// A scene from an OBJ file and its MTL libraries (`Kd` reflectance, `Ke` emission); face i becomes polygon i."])
        .with_params_info(["path: &str", "Scene"])
        .register_into_engine(engine, move |path: &str| -> RhaiResult<SceneHandle> {
            let file = c
                .resolve_read(path)
                .map_err(|e| runtime_error(format!("load_obj: {e}")))?;
            c.check_obj_libraries(&file)
                .map_err(|e| runtime_error(format!("load_obj: {e}")))?;
            let scene = crate::scene::obj::load_obj_with(&file, c.control())
                .map_err(|e| super::lib_error("load_obj", e))?;
            Ok(SceneHandle::new(scene))
        });

    FuncRegistration::new("add_polygon")
        .with_comments(["/// Adds a planar face (points counter-clockwise seen from the front); returns its id. A non-convex or non-planar face is split into pieces with consecutive ids (see `s.diagnostics()`); the first piece gets the returned id."])
        .with_params_info(["points: Array", "mat: Material", "i64"])
        .register_into_engine(engine, |s: &mut SceneHandle, pts: Dynamic, mat: Dynamic| -> RhaiResult<i64> {
            let pts = to_points(&pts, "points")?;
            let m = to_material(&mat, "add_polygon")?;
            let ids = s.modify(|sc| sc.add_polygon(&pts, m)).map_err(|e| scene_err("add_polygon", e))?;
            Ok(ids[0] as i64)
        });
    FuncRegistration::new("add_face")
        .with_comments([
            "/// Like `add_polygon`, but returns the ids of every convex piece the face became.",
        ])
        .with_params_info(["points: Array", "mat: Material", "Array"])
        .register_into_engine(
            engine,
            |s: &mut SceneHandle, pts: Dynamic, mat: Dynamic| -> RhaiResult<Array> {
                let pts = to_points(&pts, "points")?;
                let m = to_material(&mat, "add_face")?;
                s.modify(|sc| sc.add_polygon(&pts, m))
                    .map(ids)
                    .map_err(|e| scene_err("add_face", e))
            },
        );
    FuncRegistration::new("add_quad")
        .with_comments([
            "/// Adds the parallelogram o, o+u, o+u+v, o+v (front = u × v); returns its id.",
        ])
        .with_params_info(["origin", "edge_u", "edge_v", "mat: Material", "i64"])
        .register_into_engine(
            engine,
            |s: &mut SceneHandle,
             o: Dynamic,
             u: Dynamic,
             v: Dynamic,
             mat: Dynamic|
             -> RhaiResult<i64> {
                let (o, u, v) = (
                    to_point(&o, "origin")?,
                    to_point(&u, "edge_u")?,
                    to_point(&v, "edge_v")?,
                );
                let m = to_material(&mat, "add_quad")?;
                s.modify(|sc| sc.add_quad(o, u, v, m))
                    .map(|i| i as i64)
                    .map_err(|e| scene_err("add_quad", e))
            },
        );
    let boxlike: [(&str, &str, BoxFn); 2] = [
        (
            "add_box",
            "/// Adds an axis-aligned box with outward faces; returns the 6 ids (−x, +x, −y, +y, −z, +z).",
            Scene::add_box,
        ),
        (
            "add_room",
            "/// Adds a room: an axis-aligned box with inward faces; returns the 6 ids (floor, ceiling, −x, +x, −z, +z).",
            Scene::add_room,
        ),
    ];
    for (name, doc, f) in boxlike {
        FuncRegistration::new(name)
            .with_comments([doc])
            .with_params_info(["min", "max", "mat: Material", "Array"])
            .register_into_engine(
                engine,
                move |s: &mut SceneHandle,
                      lo: Dynamic,
                      hi: Dynamic,
                      mat: Dynamic|
                      -> RhaiResult<Array> {
                    let (lo, hi) = (to_point(&lo, "min")?, to_point(&hi, "max")?);
                    let m = to_material(&mat, name)?;
                    s.modify(|sc| f(sc, lo, hi, m))
                        .map(ids)
                        .map_err(|e| scene_err(name, e))
                },
            );
    }
    FuncRegistration::new("add_prism")
        .with_comments(["/// Extrudes a base polygon (counter-clockwise seen from where `height` points) along `height` (a vector, or a number for +y); outward faces: base, top, then one side per edge. Returns the ids."])
        .with_params_info(["base: Array", "height", "mat: Material", "Array"])
        .register_into_engine(engine, |s: &mut SceneHandle, base: Dynamic, h: Dynamic, mat: Dynamic| -> RhaiResult<Array> {
            let base = to_points(&base, "base")?;
            let h = match to_number(&h) {
                Some(y) => DVec3::new(0.0, y, 0.0),
                None => to_point(&h, "height")?,
            };
            let m = to_material(&mat, "add_prism")?;
            s.modify(|sc| sc.add_prism(&base, h, m)).map(ids).map_err(|e| scene_err("add_prism", e))
        });
    FuncRegistration::new("add_pyramid")
        .with_comments(["/// Adds a pyramid: the base polygon (counter-clockwise seen from the apex) and one triangle per edge to `apex`; outward faces, base first. Returns the ids."])
        .with_params_info(["base: Array", "apex", "mat: Material", "Array"])
        .register_into_engine(engine, |s: &mut SceneHandle, base: Dynamic, apex: Dynamic, mat: Dynamic| -> RhaiResult<Array> {
            let base = to_points(&base, "base")?;
            let apex = to_point(&apex, "apex")?;
            let m = to_material(&mat, "add_pyramid")?;
            s.modify(|sc| sc.add_pyramid(&base, apex, m)).map(ids).map_err(|e| scene_err("add_pyramid", e))
        });
    FuncRegistration::new("scene_library")
        .with_comments([
            "/// A scene of the paper built in Rust: `scene_library(\"pyramid_floor\")`, `\"exhibit_room\"`, or `\"gallery\"` with `#{ seed, groups, shelves }`.",
        ])
        .with_params_info(["name: &str", "options: Map", "Scene"])
        .register_into_engine(engine, |name: &str, map: Map| scene_library(name, map));
    FuncRegistration::new("scene_library")
        .with_comments(["/// A scene of the paper built in Rust, with default options."])
        .with_params_info(["name: &str", "Scene"])
        .register_into_engine(engine, |name: &str| scene_library(name, Map::new()));
    FuncRegistration::new("add_scene")
        .with_comments([
            "/// Appends copies of every polygon of another scene; returns their new ids.",
        ])
        .with_params_info(["other: Scene", "Array"])
        .register_into_engine(
            engine,
            |s: &mut SceneHandle, other: SceneHandle| -> RhaiResult<Array> {
                let o = other.snapshot();
                s.modify(|sc| sc.append(&o))
                    .map(|r| ids(r.collect()))
                    .map_err(|e| scene_err("add_scene", e))
            },
        );
    FuncRegistration::new("set_material")
        .with_comments(["/// Replaces the material of polygon `id`."])
        .with_params_info(["id: i64", "mat: Material"])
        .register_into_engine(
            engine,
            |s: &mut SceneHandle, id: i64, mat: Dynamic| -> RhaiResult<()> {
                let id = to_index(id, "id")?;
                let m = to_material(&mat, "set_material")?;
                s.modify(|sc| match sc.polygons.get_mut(id) {
                    Some(p) => {
                        p.material = m;
                        Ok(())
                    }
                    None => Err(runtime_error(format!(
                        "set_material: no polygon {id}; the scene has {}",
                        sc.polygons.len()
                    ))),
                })
            },
        );
    FuncRegistration::new("polygon_count")
        .with_comments(["/// Number of polygons."])
        .with_params_info(["i64"])
        .register_into_engine(engine, |s: &mut SceneHandle| {
            s.snapshot().polygon_count() as i64
        });
    FuncRegistration::new("emitters")
        .with_comments(["/// Ids of the polygons that emit."])
        .with_params_info(["Array"])
        .register_into_engine(engine, |s: &mut SceneHandle| ids(s.snapshot().emitters()));
    FuncRegistration::new("bounds")
        .with_comments(["/// `#{ min: [x,y,z], max: [x,y,z], size: diagonal }` of the scene (min/max are () when empty)."])
        .with_params_info(["Map"])
        .register_into_engine(engine, |s: &mut SceneHandle| bounds_map(&s.snapshot()));
    FuncRegistration::new("size")
        .with_comments(["/// The bounding-box diagonal (1 for an empty scene): the scale of relative tolerances."])
        .with_params_info(["f64"])
        .register_into_engine(engine, |s: &mut SceneHandle| s.snapshot().size());
    FuncRegistration::new("total_area")
        .with_comments(["/// Sum of polygon areas (m²)."])
        .with_params_info(["f64"])
        .register_into_engine(engine, |s: &mut SceneHandle| {
            s.snapshot().polygons.iter().map(|p| p.area).sum::<f64>()
        });
    FuncRegistration::new("polygon")
        .with_comments(["/// `#{ id, vertices, normal, centroid, area, reflectance, emission }` of polygon `id`."])
        .with_params_info(["id: i64", "Map"])
        .register_into_engine(engine, |s: &mut SceneHandle, id: i64| -> RhaiResult<Map> {
            polygon_info(&s.snapshot(), to_index(id, "id")?)
        });
    FuncRegistration::new("diagnostics")
        .with_comments(["/// Warnings raised while building: array of `#{ location, message }`."])
        .with_params_info(["Array"])
        .register_into_engine(engine, |s: &mut SceneHandle| -> Array {
            s.snapshot()
                .diagnostics
                .iter()
                .map(|d| {
                    let mut m = Map::new();
                    m.insert("location".into(), d.location.clone().into());
                    m.insert("message".into(), d.message.clone().into());
                    Dynamic::from_map(m)
                })
                .collect()
        });
    let c = ctx.clone();
    FuncRegistration::new("coincident_pairs")
        .with_comments(["/// Pairs of polygons in one plane, facing the same way, whose interiors overlap (z-fighting): array of `#{ a: id, b: id, overlap_area: m² }` with a < b, sorted. The later polygon of a pair lies on the earlier one (lifted by 1e-6 of the scene size before any stage runs), so `a` is dark where `b` covers it and the light there is counted once; add them in the other order to put `a` on top. `global_pass` and `solve` warn about them.\n///\n/// ```rhai\n/// let s = scene();\n/// let m = material(#{ reflectance: [0.5, 0.5, 0.5] });\n/// s.add_quad([0, 0, 0], [0, 0, 1], [1, 0, 0], m);\n/// s.add_quad([0.5, 0, 0.5], [0, 0, 1], [1, 0, 0], m);\n/// s.coincident_pairs() // [#{ a: 0, b: 1, overlap_area: 0.25 }]\n/// ```"])
        .with_params_info(["Array"])
        .register_into_engine(engine, move |s: &mut SceneHandle| -> RhaiResult<Array> {
            let sc = s.snapshot();
            Ok(coincident_pairs(&sc, c.control())
                .map_err(|_| super::cancelled())?
                .map_err(|e| scene_err("coincident_pairs", e))?
                .into_iter()
                .map(|(a, b)| {
                    let mut m = Map::new();
                    m.insert("a".into(), Dynamic::from_int(a as i64));
                    m.insert("b".into(), Dynamic::from_int(b as i64));
                    m.insert(
                        "overlap_area".into(),
                        Dynamic::from_float(sc.coincident_overlap_area(a, b)),
                    );
                    Dynamic::from_map(m)
                })
                .collect())
        });
    let c = ctx.clone();
    FuncRegistration::new("stats")
        .with_comments(["/// `#{ polygons, emitters, area, size, diagnostics, coincident_pairs }` of a scene (`coincident_pairs` counts the pairs `s.coincident_pairs()` lists, and is `()` when that search runs over its budget: thousands of polygons piled in one plane, or a fan of some 20,000 triangles around one vertex; `s.coincident_pairs()` then fails saying so)."])
        .with_params_info(["Map"])
        .register_into_engine(engine, move |s: &mut SceneHandle| -> RhaiResult<Map> {
            let sc = s.snapshot();
            let mut m = Map::new();
            m.insert(
                "polygons".into(),
                Dynamic::from_int(sc.polygon_count() as i64),
            );
            m.insert(
                "emitters".into(),
                Dynamic::from_int(sc.emitters().len() as i64),
            );
            m.insert(
                "area".into(),
                Dynamic::from_float(sc.polygons.iter().map(|p| p.area).sum()),
            );
            m.insert("size".into(), Dynamic::from_float(sc.size()));
            m.insert(
                "diagnostics".into(),
                Dynamic::from_int(sc.diagnostics.len() as i64),
            );
            // A search over its budget leaves the count unknown, not the
            // other figures: `coincident_pairs()` is the call that says why.
            m.insert(
                "coincident_pairs".into(),
                coincident_pairs(&sc, c.control())
                    .map_err(|_| super::cancelled())?
                    .map_or(Dynamic::UNIT, |p| Dynamic::from_int(p.len() as i64)),
            );
            Ok(m)
        });
}

/// How many coincident pairs a warning names before it says "…".
const WARN_PAIRS_LISTED: usize = 3;

/// The coincident pairs of `s`, stacked or not, sorted.
fn coincident_pairs(
    s: &Scene,
    control: &Control,
) -> Result<Result<Vec<(PolygonId, PolygonId)>, SceneError>, Cancelled> {
    let mut pairs = s.stacked.clone();
    match s.coincident_overlaps_with(control)? {
        Ok(found) => pairs.extend(found),
        Err(e) => return Ok(Err(e)),
    }
    pairs.sort_unstable();
    pairs.dedup();
    Ok(Ok(pairs))
}

/// The warning a stage prints before it solves a scene with z-fighting
/// pairs ([`Scene::stacked`], or still coincident), naming the first few
/// and the total; `None` when there are none.
pub fn coincident_warning(s: &Scene, control: &Control) -> Result<Option<String>, Cancelled> {
    let pairs = match coincident_pairs(s, control)? {
        Ok(pairs) => pairs,
        Err(e) => return Ok(Some(format!("coincident polygons not stacked: {e}"))),
    };
    let n = pairs.len();
    if n == 0 {
        return Ok(None);
    }
    let mut listed: Vec<String> = pairs
        .iter()
        .take(WARN_PAIRS_LISTED)
        .map(|(a, b)| format!("{a} & {b}"))
        .collect();
    if n > WARN_PAIRS_LISTED {
        listed.push("…".into());
    }
    let (pairs_word, which) = if n == 1 {
        (
            "pair",
            "the later lies on the earlier, which is dark beneath it",
        )
    } else {
        (
            "pairs",
            "the later of each lies on the earlier, which is dark beneath it",
        )
    };
    Ok(Some(format!(
        "scene has {n} coincident overlapping polygon {pairs_word} ({}): {which}; reorder or move them if that is not meant (see s.coincident_pairs())",
        listed.join(", ")
    )))
}

/// The scenes of [`crate::scene::library`] by name.
fn scene_library(name: &str, map: Map) -> RhaiResult<SceneHandle> {
    use crate::scene::library;
    let call = "scene_library";
    let built = match name {
        "pyramid_floor" | "exhibit_room" => {
            Options::new(call, map, &[])?;
            if name == "pyramid_floor" {
                library::pyramid_floor()
            } else {
                library::exhibit_room()
            }
        }
        "gallery" => {
            let o = Options::new(call, map, &["seed", "groups", "shelves"])?;
            let mut g = library::GalleryOptions::default();
            let count = |key: &str| -> RhaiResult<Option<usize>> {
                o.int(key)?
                    .map(|v| {
                        usize::try_from(v).map_err(|_| {
                            runtime_error(format!(
                                "{call}: expected a non-negative integer for `{key}`, got {v}"
                            ))
                        })
                    })
                    .transpose()
            };
            if let Some(x) = o.int("seed")? {
                g.seed = x as u64;
            }
            if let Some(x) = count("groups")? {
                g.groups = x;
            }
            if let Some(x) = count("shelves")? {
                g.shelves = x;
            }
            library::gallery_with(&g)
        }
        other => {
            return Err(runtime_error(format!(
                "{call}: no scene \"{other}\"; expected one of \"pyramid_floor\", \"exhibit_room\", \"gallery\""
            )));
        }
    };
    built.map(SceneHandle::new).map_err(|e| scene_err(call, e))
}

type BoxFn = fn(&mut Scene, DVec3, DVec3, Material) -> Result<Vec<PolygonId>, SceneError>;

fn scene_summary(s: &Scene) -> String {
    let e = s.emitters().len();
    format!(
        "scene({} polygon{}, {e} emitter{})",
        s.polygon_count(),
        if s.polygon_count() == 1 { "" } else { "s" },
        if e == 1 { "" } else { "s" }
    )
}
