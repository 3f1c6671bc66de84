//! Bindings for the `render` stage (see API.md): `camera`, `g.render`,
//! `img.save`, `difference`, `plot`. Registered by
//! [`super::create_engine`].
//!
//! Images are plain values ([`Image`] is cloned on copy, as Rhai values
//! are); files go through [`ScriptContext::resolve_write`] so the sandbox
//! applies.

use super::ScriptContext;
use super::convert::{RhaiResult, runtime_error, to_number};
use super::global::GlobalHandle;
use super::lib_error;
use super::options::Options;
use crate::render::{
    Camera, DiffOptions, EdgeClass, Image, PlotSpec, RenderOptions, SaveOptions, Tonemap,
    difference_image, draw_overlay, leaf_outline_segments, polygon_edge_segments, render,
    segments_from_discontinuities,
};
use crate::scene::Spectrum;
use rhai::{Array, Dynamic, Engine, FuncRegistration, Map};

/// A plot being specified by a script; `p.save(path)` draws it.
#[derive(Clone, Debug)]
pub struct PlotHandle(PlotSpec);

fn camera(limits: &super::Limits, map: Map) -> RhaiResult<Camera> {
    let call = "camera";
    let o = Options::new(
        call,
        map,
        &["eye", "target", "up", "fov", "width", "height"],
    )?;
    let eye = o
        .point("eye")?
        .ok_or_else(|| runtime_error("camera: `eye` is required"))?;
    let target = o
        .point("target")?
        .ok_or_else(|| runtime_error("camera: `target` is required"))?;
    let up = o.point("up")?.unwrap_or(crate::geom::DVec3::Y);
    let fov = o.number("fov")?.unwrap_or(60.0);
    let side = |key: &str, d: i64| -> RhaiResult<u32> {
        let v = o.int(key)?.unwrap_or(d);
        u32::try_from(v).ok().filter(|&x| x > 0).ok_or_else(|| {
            runtime_error(format!(
                "camera: expected a positive integer for `{key}`, got {v}"
            ))
        })
    };
    let (w, h) = (side("width", 320)?, side("height", 240)?);
    limits
        .check_image_pixels(call, w, h)
        .map_err(runtime_error)?;
    Camera::new(eye, target, up, fov, w, h).map_err(|e| lib_error(call, e))
}

/// Reads the sampling options shared by renders (`samples`).
pub(crate) fn render_options(
    o: &Options,
    call: &str,
    limits: &super::Limits,
) -> RhaiResult<RenderOptions> {
    let mut r = RenderOptions {
        max_image_pixels: limits.max_image_pixels,
        ..RenderOptions::default()
    };
    if let Some(s) = o.int("samples")? {
        r.samples_per_pixel = u32::try_from(s).ok().filter(|&x| x > 0).ok_or_else(|| {
            runtime_error(format!(
                "{call}: expected a positive integer for `samples`, got {s}"
            ))
        })?;
    }
    Ok(r)
}

fn render_global(
    ctx: &ScriptContext,
    g: &GlobalHandle,
    cam: &Camera,
    map: Map,
) -> RhaiResult<Image> {
    let call = "render";
    let o = Options::new(call, map, &["samples", "overlay"])?;
    let ropts = render_options(&o, call, ctx.limits())?;
    let overlay = o
        .choice("overlay", &["none", "leaves", "edges", "discontinuities"])?
        .unwrap_or_else(|| "none".into());
    let sol = &g.solution;
    let mut img = render(
        &g.tracer,
        &g.scene,
        cam,
        &ropts,
        |id, p| sol.radiosity(id, p).unwrap_or(Spectrum::ZERO),
        ctx.control(),
    )
    .map_err(|e| lib_error(call, e))?;
    let segs = match overlay.as_str() {
        "leaves" => {
            let outlines: Vec<_> = (0..g.scene.polygon_count())
                .flat_map(|id| sol.leaves(id).into_iter().map(|(o, _)| o))
                .collect();
            leaf_outline_segments(&outlines, EdgeClass::Outline)
        }
        "edges" => polygon_edge_segments(&g.scene),
        "discontinuities" => match &g.discontinuities {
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

fn save_image(ctx: &ScriptContext, img: &Image, path: &str, map: Map) -> RhaiResult<()> {
    let call = "save";
    let o = Options::new(call, map, &["exposure", "tonemap"])?;
    let mut s = SaveOptions {
        exposure: o.number("exposure")?,
        ..Default::default()
    };
    if let Some(t) = o.choice("tonemap", &Tonemap::NAMES)? {
        s.tonemap = Tonemap::parse(&t).unwrap_or_default();
    }
    let resolved = writable(ctx, call, path)?;
    img.save(&resolved, &s).map_err(|e| lib_error(call, e))
}

/// The sandboxed path for writing `path`, its folder created.
pub(crate) fn writable(
    ctx: &ScriptContext,
    call: &str,
    path: &str,
) -> RhaiResult<std::path::PathBuf> {
    let resolved = ctx.resolve_write(path).map_err(|e| lib_error(call, e))?;
    if let Some(dir) = resolved.parent() {
        std::fs::create_dir_all(dir).map_err(|e| {
            runtime_error(format!(
                "{call}: cannot create the folder {}: {e}",
                dir.display()
            ))
        })?;
    }
    Ok(resolved)
}

fn numbers(v: &Dynamic, what: &str) -> RhaiResult<Vec<f64>> {
    let a = v
        .read_lock::<Array>()
        .ok_or_else(|| runtime_error(format!("plot: expected an array of numbers for `{what}`")))?;
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            to_number(x)
                .ok_or_else(|| runtime_error(format!("plot: `{what}[{i}]` is not a number")))
        })
        .collect()
}

fn plot_spec(map: Map) -> RhaiResult<PlotHandle> {
    let o = Options::new(
        "plot",
        map,
        &[
            "x", "y", "log_x", "log_y", "title", "labels", "x_label", "y_label", "width", "height",
        ],
    )?;
    let mut spec = PlotSpec {
        x: numbers(&o.dynamic("x").unwrap_or_default(), "x")?,
        log_x: o.bool("log_x")?.unwrap_or(false),
        log_y: o.bool("log_y")?.unwrap_or(false),
        title: o.string("title")?.unwrap_or_default(),
        x_label: o.string("x_label")?.unwrap_or_default(),
        y_label: o.string("y_label")?.unwrap_or_default(),
        ..Default::default()
    };
    let labels = o.array("labels")?.unwrap_or_default();
    let ys = o.array("y")?.unwrap_or_default();
    // One series may be given bare: `y: [1, 2, 3]`.
    let ys = if ys.iter().all(|v| to_number(v).is_some()) && !ys.is_empty() {
        vec![Dynamic::from_array(ys)]
    } else {
        ys
    };
    for (i, s) in ys.iter().enumerate() {
        let name = labels
            .get(i)
            .map(|l| l.to_string())
            .unwrap_or_else(|| format!("series {}", i + 1));
        spec.series.push((name, numbers(s, &format!("y[{i}]"))?));
    }
    for (key, slot) in [("width", &mut spec.width), ("height", &mut spec.height)] {
        if let Some(v) = o.int(key)? {
            *slot =
                u32::try_from(v).map_err(|_| runtime_error(format!("plot: bad `{key}` {v}")))?;
        }
    }
    Ok(PlotHandle(spec))
}

fn difference(limits: &super::Limits, a: &Image, b: &Image, map: Map) -> RhaiResult<Map> {
    let o = Options::new("difference", map, &["scale", "legend"])?;
    let opts = DiffOptions {
        scale: o.positive("scale")?,
        legend: o.bool("legend")?.unwrap_or(DiffOptions::default().legend),
    };
    let (img, st) = difference_image(a, b, &opts).map_err(|e| lib_error("difference", e))?;
    // The legend adds rows: a difference of differences must not grow
    // past the sandbox's image limit.
    limits
        .check_image_pixels("difference", img.width(), img.height())
        .map_err(runtime_error)?;
    let mut m = Map::new();
    m.insert("image".into(), Dynamic::from(img));
    m.insert("rms".into(), Dynamic::from_float(st.rms));
    m.insert("max".into(), Dynamic::from_float(st.max));
    m.insert("mean".into(), Dynamic::from_float(st.mean));
    m.insert("scale".into(), Dynamic::from_float(st.scale));
    Ok(m)
}

/// Registers the `render` stage's types and functions.
pub fn register(engine: &mut Engine, ctx: &ScriptContext) {
    engine
        .register_type_with_name::<Camera>("Camera")
        .register_type_with_name::<Image>("Image")
        .register_type_with_name::<PlotHandle>("Plot")
        .register_get("width", |i: &mut Image| i64::from(i.width()))
        .register_get("height", |i: &mut Image| i64::from(i.height()))
        .register_fn("to_string", |i: &mut Image| {
            format!("image({}×{})", i.width(), i.height())
        })
        .register_fn("to_string", |c: &mut Camera| {
            format!("camera({}×{}, fov {})", c.width, c.height, c.fov)
        });
    FuncRegistration::new("camera")
        .with_comments(["/// A pinhole camera: `camera(#{ eye, target, up: [0,1,0], fov: 60 (degrees, horizontal), width: 320, height: 240 })`."])
        .with_params_info(["options: Map", "Camera"])
        .register_into_engine(engine, {
            let limits = ctx.limits().clone();
            move |map: Map| camera(&limits, map)
        });
    let c = ctx.clone();
    FuncRegistration::new("render")
        .with_comments(["/// Renders radiance B/π of the flat global leaves: `g.render(cam, #{ samples: 4, overlay: \"none\"/\"leaves\"/\"edges\"/\"discontinuities\" })`."])
        .with_params_info(["cam: Camera", "options: Map", "Image"])
        .register_into_engine(engine, move |g: &mut GlobalHandle, cam: Camera, map: Map| {
            render_global(&c, g, &cam, map)
        });
    let c = ctx.clone();
    FuncRegistration::new("render")
        .with_comments([
            "/// Renders radiance B/π of the flat global leaves with 4 samples per pixel.",
        ])
        .with_params_info(["cam: Camera", "Image"])
        .register_into_engine(engine, move |g: &mut GlobalHandle, cam: Camera| {
            render_global(&c, g, &cam, Map::new())
        });
    let c = ctx.clone();
    FuncRegistration::new("save")
        .with_comments(["/// Saves as PNG (sRGB, auto exposure) or EXR (linear) by extension."])
        .with_params_info(["path: &str", "()"])
        .register_into_engine(engine, move |i: &mut Image, path: &str| {
            save_image(&c, i, path, Map::new())
        });
    let c = ctx.clone();
    FuncRegistration::new("save")
        .with_comments([
            "/// Saves with `#{ exposure: stops, tonemap: \"linear\"/\"reinhard\"/\"filmic\" }`.",
        ])
        .with_params_info(["path: &str", "options: Map", "()"])
        .register_into_engine(engine, move |i: &mut Image, path: &str, map: Map| {
            save_image(&c, i, path, map)
        });
    FuncRegistration::new("pixel")
        .with_comments(["/// Linear [r,g,b] of pixel (x, y) from the top left."])
        .with_params_info(["x: i64", "y: i64", "Array"])
        .register_into_engine(
            engine,
            |i: &mut Image, x: i64, y: i64| -> RhaiResult<Array> {
                let px = u32::try_from(x)
                    .ok()
                    .zip(u32::try_from(y).ok())
                    .and_then(|(x, y)| i.pixel(x, y))
                    .ok_or_else(|| {
                        runtime_error(format!(
                            "pixel: ({x}, {y}) is outside the {}×{} image",
                            i.width(),
                            i.height()
                        ))
                    })?;
                Ok(px
                    .iter()
                    .map(|&c| Dynamic::from_float(f64::from(c)))
                    .collect())
            },
        );
    FuncRegistration::new("difference")
        .with_comments(["/// False-colour difference a − b: `#{ image, rms, max, mean, scale }`; options `#{ scale, legend }`."])
        .with_params_info(["a: Image", "b: Image", "options: Map", "Map"])
        .register_into_engine(engine, {
            let limits = ctx.limits().clone();
            move |a: Image, b: Image, map: Map| difference(&limits, &a, &b, map)
        });
    FuncRegistration::new("difference")
        .with_comments(["/// False-colour difference a − b: `#{ image, rms, max, mean, scale }`."])
        .with_params_info(["a: Image", "b: Image", "Map"])
        .register_into_engine(engine, {
            let limits = ctx.limits().clone();
            move |a: Image, b: Image| difference(&limits, &a, &b, Map::new())
        });
    FuncRegistration::new("plot")
        .with_comments(["/// A line plot: `plot(#{ x: [...], y: [series...], labels: [names], log_x, log_y, title, x_label, y_label, width, height })`; save it with `.save(path)` (PNG)."])
        .with_params_info(["options: Map", "Plot"])
        .register_into_engine(engine, plot_spec);
    let c = ctx.clone();
    FuncRegistration::new("save")
        .with_comments(["/// Draws the plot into a PNG file."])
        .with_params_info(["path: &str", "()"])
        .register_into_engine(
            engine,
            move |p: &mut PlotHandle, path: &str| -> RhaiResult<()> {
                let resolved = writable(&c, "save", path)?;
                crate::render::plot(&p.0, &resolved).map_err(|e| lib_error("save", e))
            },
        );
}
