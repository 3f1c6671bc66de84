//! OBJ/MTL import.
//!
//! Geometry is parsed by tobj (polygons kept intact, positions in f64); the
//! OBJ text is also scanned here, line by line, because tobj reports neither
//! line numbers nor material names and accepts out-of-range or zero indices
//! in some paths. Materials (`Kd`, `Ke`) are read by a small MTL parser of our
//! own: tobj panics on a short colour line such as `Ke 1 2`. The tobj call is
//! still guarded by `catch_unwind`, so no panic inside it reaches the caller.
//!
//! # Numbering
//!
//! Faces (`f` statements) are taken in file order across all objects and
//! groups. The i-th *kept* face becomes polygon id i. A face that has to be
//! split (non-convex into convex pieces, non-planar into triangles) keeps id
//! i for its first piece; its other pieces are appended after all faces, in
//! face order. So with K kept faces, ids `0..K` are the faces and ids from K
//! on are extra pieces; a warning names the ids each split face took.
//!
//! # Bad faces
//!
//! * Degenerate faces — fewer than three vertices, fewer than three distinct
//!   vertices, zero area, all vertices collinear — are **skipped with a
//!   warning** naming the line; real files often hold a few. Ids stay dense:
//!   they count kept faces only.
//! * Non-finite coordinates, out-of-range or zero indices, self-intersecting
//!   outlines, faces beyond [`super::MAX_FACE_VERTICES`] vertices and syntax
//!   errors are **errors** naming the file and line.
//!
//! # Materials
//!
//! `Kd` is the reflectance and `Ke` the emitted exitance (W/m²), each given
//! as `r g b` or a single grey value. A material without `Kd` reflects like
//! [`Material::DEFAULT_GREY`]; without `Ke` it does not emit. A material is
//! validated when a face uses it: `Kd` outside [0, 1) or a negative `Ke` is
//! an error naming the material, the MTL file and its line. A missing MTL
//! file or an unknown material name is a warning, and the faces get
//! [`Material::DEFAULT_GREY`]. Faces before any `usemtl` get the default grey
//! without a warning.

use super::{ConvexPieces, Diagnostic, MAX_POLYGONS, Material, Scene, SceneError, convex_pieces};
use crate::control::{Cancelled, Control};
use crate::geom::DVec3;
use crate::scene::Spectrum;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Why an OBJ/MTL file could not be imported.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ObjError {
    /// The file could not be read.
    #[error("{path}: cannot read: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        message: String,
    },
    /// The file is malformed somewhere no line is known for (reported by
    /// the OBJ parser itself).
    #[error("{path}: {message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What was expected and where.
        message: String,
    },
    /// A statement of the OBJ or MTL file is malformed.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The OBJ or MTL file.
        path: PathBuf,
        /// Line number, from 1.
        line: usize,
        /// What was found and what was expected.
        message: String,
    },
    /// A face was rejected by the scene's validation.
    #[error("{path}:{line}: face {face}: {source}")]
    Face {
        /// The OBJ file.
        path: PathBuf,
        /// Line of the `f` statement, from 1.
        line: usize,
        /// Index of the face among the file's `f` statements, from 0.
        face: usize,
        /// Why the face was rejected.
        source: SceneError,
    },
    /// A face has a vertex with a NaN or infinite coordinate.
    #[error(
        "{path}:{line}: face {face}: vertex {vertex} (defined on line {vertex_line}) has a non-finite coordinate {value:?}; expected finite numbers"
    )]
    NonFinite {
        /// The OBJ file.
        path: PathBuf,
        /// Line of the `f` statement, from 1.
        line: usize,
        /// Index of the face among the file's `f` statements, from 0.
        face: usize,
        /// Position of the vertex within the face, from 0.
        vertex: usize,
        /// Line of the `v` statement, from 1.
        vertex_line: usize,
        /// The offending point.
        value: [f64; 3],
    },
    /// A material used by a face is outside the physical ranges.
    #[error("{path}:{line}: material `{material}`: {source}")]
    Material {
        /// The MTL file.
        path: PathBuf,
        /// Line of the offending `Kd`/`Ke` statement, from 1.
        line: usize,
        /// The material's name.
        material: String,
        /// Which range was violated.
        source: SceneError,
    },
    /// The file would make more polygons than a scene may hold.
    #[error("{path}: the file makes more than {limit} polygons")]
    TooManyPolygons {
        /// The OBJ file.
        path: PathBuf,
        /// [`MAX_POLYGONS`].
        limit: usize,
    },
    /// The user cancelled the import ([`load_obj_with`]).
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// Loads an OBJ file and its MTL libraries (resolved relative to the OBJ's
/// directory) into a new scene. Warnings (skipped degenerate faces, split
/// faces, missing materials) are in the scene's diagnostics. See the module
/// documentation for the numbering and validation rules.
pub fn load_obj(path: &Path) -> Result<Scene, ObjError> {
    load_obj_with(path, &Control::none())
}

/// [`load_obj`], checking `control` between stages, every
/// [`CANCEL_CHECK_FACES`] faces and in the coincident search
/// ([`Scene::stack_coincident_with`]): a file of millions of faces, or a
/// fan of 20,000 triangles, takes seconds.
pub fn load_obj_with(path: &Path, control: &Control) -> Result<Scene, ObjError> {
    let obj = read_text(path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut loader = |name: &str| -> Result<MtlSource, ObjError> {
        let p = dir.join(name);
        match std::fs::read(&p) {
            Ok(bytes) => Ok(MtlSource::Text {
                text: utf8(&p, bytes)?,
                path: p,
            }),
            Err(e) => Ok(MtlSource::Missing(format!("{}: {e}", p.display()))),
        }
    };
    import(&obj, path, &mut loader, None, control)
}

/// Faces converted between two checks of the control in [`load_obj_with`].
pub const CANCEL_CHECK_FACES: usize = 4096;

/// Imports OBJ text without touching the filesystem. `mtl`, when given, is
/// the material library for every `mtllib` statement (and is used even when
/// the OBJ has none); without it every `mtllib` is reported missing. `name`
/// stands for the file in messages (the MTL is called `<name>.mtl`).
pub fn load_obj_from_str(obj: &str, mtl: Option<&str>, name: &str) -> Result<Scene, ObjError> {
    let mtl_path = PathBuf::from(format!("{name}.mtl"));
    let mut loader = |lib: &str| -> Result<MtlSource, ObjError> {
        Ok(MtlSource::Missing(format!(
            "`{lib}` (no material library was given)"
        )))
    };
    let given = mtl.map(|t| (mtl_path, t));
    import(obj, Path::new(name), &mut loader, given, &Control::none())
}

/// Where an `mtllib` statement led.
enum MtlSource {
    /// The library's text.
    Text { path: PathBuf, text: String },
    /// Not available, with the reason (becomes a warning).
    Missing(String),
}

fn read_text(path: &Path) -> Result<String, ObjError> {
    let bytes = std::fs::read(path).map_err(|e| ObjError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    utf8(path, bytes)
}

fn utf8(path: &Path, bytes: Vec<u8>) -> Result<String, ObjError> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
        ObjError::Syntax {
            path: path.to_path_buf(),
            line,
            message: format!("byte {at} is not UTF-8; expected a text file"),
        }
    })
}

/// One `f` statement as scanned from the text.
struct ScannedFace {
    line: usize,
    /// 0-based position indices, resolved.
    vertices: Vec<usize>,
    /// Index into `ObjScan::material_names`.
    material: Option<usize>,
}

/// What the line scan learns that tobj does not report.
#[derive(Default)]
struct ObjScan {
    faces: Vec<ScannedFace>,
    /// Line of each `v` statement.
    vertex_lines: Vec<usize>,
    /// `mtllib` statements: line and the library name.
    mtllibs: Vec<(usize, String)>,
    /// Names given to `usemtl`, with the line of their first use.
    material_names: Vec<(String, usize)>,
    /// Lines with statements we do not know: count and the first one.
    unknown: Option<(usize, usize, String)>,
}

/// Statements that are valid OBJ but carry nothing a radiosity scene needs.
const IGNORED: &[&str] = &[
    "s",
    "l",
    "p",
    "o",
    "g",
    "mg",
    "vp",
    "cstype",
    "deg",
    "bmat",
    "step",
    "curv",
    "curv2",
    "surf",
    "parm",
    "trim",
    "hole",
    "scrv",
    "sp",
    "end",
    "con",
    "lod",
    "usemap",
    "maplib",
    "shadow_obj",
    "trace_obj",
    "ctech",
    "stech",
    "bevel",
    "c_interp",
    "d_interp",
];

fn syntax(path: &Path, line: usize, message: impl Into<String>) -> ObjError {
    ObjError::Syntax {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn parse_f64(tok: Option<&str>) -> Option<f64> {
    tok.and_then(|t| t.parse::<f64>().ok())
}

/// Resolves one OBJ index (1-based, or negative relative to `count`
/// elements defined so far) to a 0-based index.
fn resolve(x: isize, count: usize, what: &str) -> Result<usize, String> {
    let n = count as isize;
    if x == 0 {
        return Err(format!(
            "{what} index 0 is invalid; OBJ indices start at 1 (or count back from -1)"
        ));
    }
    let i = if x > 0 { x - 1 } else { n + x };
    if i < 0 || i >= n {
        return Err(format!(
            "{what} index {x} is out of range: {count} {what}s are defined before this line (expected 1..={count} or -{count}..=-1)"
        ));
    }
    Ok(i as usize)
}

/// Scans the OBJ text, checking every statement tobj reads with the same
/// rules, so errors can name their line.
fn scan_obj(text: &str, path: &Path) -> Result<ObjScan, ObjError> {
    let mut s = ObjScan::default();
    let (mut n_vt, mut n_vn) = (0usize, 0usize);
    let mut current: Option<usize> = None;
    let mut names: HashMap<String, usize> = HashMap::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        if key.starts_with('#') {
            continue;
        }
        match key {
            "v" => {
                let xyz = [words.next(), words.next(), words.next()];
                if xyz.iter().any(|t| parse_f64(*t).is_none()) {
                    return Err(syntax(
                        path,
                        line,
                        format!(
                            "expected `v x y z` with three numbers, got `{}`",
                            raw.trim()
                        ),
                    ));
                }
                let rest: Vec<&str> = words.collect();
                match rest.len() {
                    0 => {}
                    1 => match parse_f64(Some(rest[0])) {
                        Some(w) if w != 0.0 => {}
                        _ => {
                            return Err(syntax(
                                path,
                                line,
                                format!("expected a non-zero weight w, got `{}`", rest[0]),
                            ));
                        }
                    },
                    3 if rest.iter().all(|t| parse_f64(Some(t)).is_some()) => {}
                    _ => {
                        return Err(syntax(
                            path,
                            line,
                            format!(
                                "expected `v x y z`, `v x y z w` or `v x y z r g b`, got `{}`",
                                raw.trim()
                            ),
                        ));
                    }
                }
                s.vertex_lines.push(line);
            }
            "vt" => {
                if parse_f64(words.next()).is_none() || parse_f64(words.next()).is_none() {
                    return Err(syntax(
                        path,
                        line,
                        format!("expected `vt u v` with two numbers, got `{}`", raw.trim()),
                    ));
                }
                n_vt += 1;
            }
            "vn" => {
                if (0..3).any(|_| parse_f64(words.next()).is_none()) {
                    return Err(syntax(
                        path,
                        line,
                        format!(
                            "expected `vn x y z` with three numbers, got `{}`",
                            raw.trim()
                        ),
                    ));
                }
                n_vn += 1;
            }
            "f" => {
                let mut vertices = Vec::new();
                for tok in words {
                    let parts: Vec<&str> = tok.split('/').collect();
                    if parts.len() > 3 || parts[0].is_empty() {
                        return Err(syntax(
                            path,
                            line,
                            format!(
                                "expected a face vertex `v`, `v/vt`, `v//vn` or `v/vt/vn`, got `{tok}`"
                            ),
                        ));
                    }
                    let counts = [
                        (s.vertex_lines.len(), "vertex"),
                        (n_vt, "texture coordinate"),
                        (n_vn, "normal"),
                    ];
                    for (k, part) in parts.iter().enumerate() {
                        if part.is_empty() {
                            continue;
                        }
                        let x: isize = part.parse().map_err(|_| {
                            syntax(
                                path,
                                line,
                                format!("expected an integer index, got `{part}` in `{tok}`"),
                            )
                        })?;
                        let r = resolve(x, counts[k].0, counts[k].1)
                            .map_err(|m| syntax(path, line, m))?;
                        if k == 0 {
                            vertices.push(r);
                        }
                    }
                }
                s.faces.push(ScannedFace {
                    line,
                    vertices,
                    material: current,
                });
            }
            "usemtl" => {
                let name = raw.trim_start()[key.len()..].trim();
                if name.is_empty() {
                    return Err(syntax(path, line, "expected `usemtl <material name>`"));
                }
                let id = *names.entry(name.to_string()).or_insert_with(|| {
                    s.material_names.push((name.to_string(), line));
                    s.material_names.len() - 1
                });
                current = Some(id);
            }
            "mtllib" => {
                let name = raw.trim_start()[key.len()..].trim();
                if name.is_empty() {
                    return Err(syntax(path, line, "expected `mtllib <file name>`"));
                }
                s.mtllibs.push((line, name.to_string()));
            }
            k if IGNORED.contains(&k) => {}
            k => {
                let u = s
                    .unknown
                    .get_or_insert((0, line, k.chars().take(40).collect()));
                u.0 += 1;
            }
        }
    }
    Ok(s)
}

/// One material as read from an MTL file.
#[derive(Clone, Debug)]
struct MtlEntry {
    path: PathBuf,
    kd: Option<([f64; 3], usize)>,
    ke: Option<([f64; 3], usize)>,
}

impl MtlEntry {
    /// The material, checked against the physical ranges.
    fn material(&self, name: &str) -> Result<Material, ObjError> {
        let reflectance = self
            .kd
            .map_or(Material::DEFAULT_GREY.reflectance, |(c, _)| Spectrum(c));
        let emission = self.ke.map_or(Spectrum::ZERO, |(c, _)| Spectrum(c));
        let m = Material {
            reflectance,
            emission,
        };
        m.validate().map(|()| m).map_err(|source| {
            let line = match source {
                SceneError::Reflectance { .. } => self.kd.map_or(0, |k| k.1),
                _ => self.ke.map_or(0, |k| k.1),
            };
            ObjError::Material {
                path: self.path.clone(),
                line,
                material: name.to_string(),
                source,
            }
        })
    }
}

/// Reads `newmtl`, `Kd` and `Ke` from MTL text; every other statement is
/// ignored. A colour is `r g b` or one grey value.
fn parse_mtl(
    text: &str,
    path: &Path,
    out: &mut HashMap<String, MtlEntry>,
    diagnostics: &mut Vec<Diagnostic>,
) -> Result<(), ObjError> {
    let mut current: Option<String> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let mut words = raw.split_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "newmtl" => {
                let name = raw.trim_start()[key.len()..].trim();
                if name.is_empty() {
                    return Err(syntax(path, line, "expected `newmtl <material name>`"));
                }
                let entry = MtlEntry {
                    path: path.to_path_buf(),
                    kd: None,
                    ke: None,
                };
                if out.insert(name.to_string(), entry).is_some() {
                    diagnostics.push(Diagnostic {
                        location: format!("{}:{line}", path.display()),
                        message: format!(
                            "material `{name}` is defined again; the later definition is used"
                        ),
                    });
                }
                current = Some(name.to_string());
            }
            "Kd" | "Ke" => {
                let toks: Vec<&str> = words.collect();
                let nums: Option<Vec<f64>> = toks.iter().map(|t| t.parse::<f64>().ok()).collect();
                let rgb = match nums.as_deref() {
                    Some(&[g]) => [g; 3],
                    Some(&[r, g, b]) => [r, g, b],
                    _ => {
                        return Err(syntax(
                            path,
                            line,
                            format!(
                                "`{key}` expects three numbers `r g b` or one grey value, got `{}`",
                                toks.join(" ")
                            ),
                        ));
                    }
                };
                let Some(entry) = current.as_ref().and_then(|n| out.get_mut(n)) else {
                    return Err(syntax(
                        path,
                        line,
                        format!("`{key}` before any `newmtl`; expected `newmtl <name>` first"),
                    ));
                };
                if key == "Kd" {
                    entry.kd = Some((rgb, line));
                } else {
                    entry.ke = Some((rgb, line));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Runs tobj on the text and returns its faces in file order (only faces it
/// keeps: arity 0 or ≥ 3), each as its vertex positions.
fn tobj_faces(text: &str, path: &Path) -> Result<Vec<Vec<DVec3>>, ObjError> {
    let opts = tobj::LoadOptions {
        triangulate: false,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let malformed = |message: String| ObjError::Malformed {
        path: path.to_path_buf(),
        message,
    };
    // Materials are read by `parse_mtl`; tobj never sees an MTL file.
    let run = || {
        tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| {
            Ok((Vec::new(), Default::default()))
        })
    };
    let (models, _) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(run))
        .map_err(|_| malformed("the OBJ parser (tobj) panicked on this file".into()))?
        .map_err(|e| malformed(format!("the OBJ parser (tobj) rejected the file: {e}")))?;
    let mut faces = Vec::new();
    let disagree = || malformed("the OBJ parser (tobj) and the line scan disagree".into());
    for m in &models {
        let mesh = &m.mesh;
        let pos = |i: u32| -> Option<DVec3> {
            let i = i as usize * 3;
            let p = mesh.positions.get(i..i + 3)?;
            Some(DVec3::new(p[0], p[1], p[2]))
        };
        let arities: Vec<usize> = if mesh.face_arities.is_empty() {
            if mesh.indices.len() % 3 != 0 {
                return Err(disagree());
            }
            vec![3; mesh.indices.len() / 3]
        } else {
            mesh.face_arities.iter().map(|&a| a as usize).collect()
        };
        let mut at = 0usize;
        for a in arities {
            let idx = mesh.indices.get(at..at + a).ok_or_else(disagree)?;
            let pts: Option<Vec<DVec3>> = idx.iter().map(|&i| pos(i)).collect();
            faces.push(pts.ok_or_else(disagree)?);
            at += a;
        }
    }
    Ok(faces)
}

fn import(
    text: &str,
    path: &Path,
    loader: &mut dyn FnMut(&str) -> Result<MtlSource, ObjError>,
    given_mtl: Option<(PathBuf, &str)>,
    control: &Control,
) -> Result<Scene, ObjError> {
    let scan = scan_obj(text, path)?;
    control.check()?;
    let mut diagnostics: Vec<Diagnostic> = Vec::new();
    let here = |line: usize| format!("{}:{line}", path.display());

    // Material libraries.
    let mut library: HashMap<String, MtlEntry> = HashMap::new();
    if let Some((p, t)) = &given_mtl {
        parse_mtl(t, p, &mut library, &mut diagnostics)?;
    } else {
        let mut seen: Vec<&str> = Vec::new();
        for (line, name) in &scan.mtllibs {
            if seen.contains(&name.as_str()) {
                continue;
            }
            seen.push(name);
            match loader(name)? {
                MtlSource::Text { path: p, text } => {
                    parse_mtl(&text, &p, &mut library, &mut diagnostics)?
                }
                MtlSource::Missing(reason) => diagnostics.push(Diagnostic {
                    location: here(*line),
                    message: format!(
                        "material library not found: {reason}; its materials become the default grey"
                    ),
                }),
            }
        }
    }
    let mut materials: Vec<Material> = Vec::with_capacity(scan.material_names.len());
    let mut used = vec![false; scan.material_names.len()];
    for f in &scan.faces {
        if let Some(m) = f.material {
            used[m] = true;
        }
    }
    for ((name, line), &used) in scan.material_names.iter().zip(&used) {
        match library.get(name) {
            Some(entry) if used => materials.push(entry.material(name)?),
            Some(_) => materials.push(Material::DEFAULT_GREY),
            None => {
                if used {
                    diagnostics.push(Diagnostic {
                        location: here(*line),
                        message: format!(
                            "unknown material `{name}`; its faces get the default grey"
                        ),
                    });
                }
                materials.push(Material::DEFAULT_GREY);
            }
        }
    }
    if let Some((count, line, key)) = &scan.unknown {
        diagnostics.push(Diagnostic {
            location: here(*line),
            message: format!(
                "{count} line(s) with unknown statements ignored (the first is `{key}`)"
            ),
        });
    }

    // Geometry from tobj, matched face by face with the scan.
    control.check()?;
    let tfaces = tobj_faces(text, path)?;
    control.check()?;
    let kept_by_tobj = scan
        .faces
        .iter()
        .filter(|f| f.vertices.is_empty() || f.vertices.len() >= 3);
    if kept_by_tobj.clone().count() != tfaces.len()
        || kept_by_tobj
            .zip(&tfaces)
            .any(|(f, t)| f.vertices.len() != t.len())
    {
        return Err(ObjError::Malformed {
            path: path.to_path_buf(),
            message: "the OBJ parser (tobj) and the line scan found different faces".into(),
        });
    }
    let mut tfaces = tfaces.into_iter();

    let mut kept: Vec<(ConvexPieces, Material, usize)> = Vec::new();
    for (fi, f) in scan.faces.iter().enumerate() {
        if fi % CANCEL_CHECK_FACES == 0 {
            control.check()?;
        }
        let n = f.vertices.len();
        if (1..3).contains(&n) {
            diagnostics.push(Diagnostic {
                location: here(f.line),
                message: format!("face {fi} has {n} vertices; a polygon needs at least 3: skipped"),
            });
            continue;
        }
        let pts = tfaces.next().unwrap_or_default();
        let material = f.material.map_or(Material::DEFAULT_GREY, |m| materials[m]);
        match convex_pieces(&pts) {
            Ok(p) => kept.push((p, material, f.line)),
            Err(e @ (SceneError::TooFewVertices(_) | SceneError::Degenerate)) => {
                diagnostics.push(Diagnostic {
                    location: here(f.line),
                    message: format!("face {fi} is degenerate ({e}): skipped"),
                });
            }
            Err(SceneError::NonFinite { index, value }) => {
                return Err(ObjError::NonFinite {
                    path: path.to_path_buf(),
                    line: f.line,
                    face: fi,
                    vertex: index,
                    vertex_line: f
                        .vertices
                        .get(index)
                        .and_then(|&v| scan.vertex_lines.get(v))
                        .copied()
                        .unwrap_or(0),
                    value,
                });
            }
            Err(source) => {
                return Err(ObjError::Face {
                    path: path.to_path_buf(),
                    line: f.line,
                    face: fi,
                    source,
                });
            }
        }
    }
    if scan.faces.is_empty() {
        diagnostics.push(Diagnostic {
            location: path.display().to_string(),
            message: "the file has no faces; the scene is empty".into(),
        });
    }
    let total: usize = kept.iter().map(|k| k.0.pieces.len()).sum();
    if total > MAX_POLYGONS {
        return Err(ObjError::TooManyPolygons {
            path: path.to_path_buf(),
            limit: MAX_POLYGONS,
        });
    }

    let mut scene = Scene::new();
    for (p, m, _) in &kept {
        scene.push_pieces(p, 0..1, *m);
    }
    for (id, (p, m, line)) in kept.iter().enumerate() {
        let k = p.pieces.len();
        if k > 1 {
            let extra = scene.push_pieces(p, 1..k, *m);
            if let Some(note) = &p.note {
                diagnostics.push(Diagnostic {
                    location: here(*line),
                    message: format!(
                        "polygon {id}: {note}; the first piece keeps id {id}, the others take ids {}..={}",
                        extra[0],
                        extra[extra.len() - 1]
                    ),
                });
            }
        }
    }
    // Face order decides which of a coincident pair is on top.
    let before = scene.diagnostics.len();
    scene.stack_coincident_with(control)?;
    // A search over its budget says so in the scene's notes.
    diagnostics.extend(scene.diagnostics.drain(before..).map(|d| Diagnostic {
        location: path.display().to_string(),
        message: format!("{}: {}", d.location, d.message),
    }));
    let pairs = scene.stacked.clone();
    for &(a, b) in pairs.iter().take(20) {
        diagnostics.push(Diagnostic {
            location: format!("{}: polygons {a} and {b}", path.display()),
            message: format!(
                "coincident and overlapping (z-fighting): {b}, the later face, lies on {a}, \
                 which is dark beneath it; reorder the faces or move one apart if that is not meant"
            ),
        });
    }
    if pairs.len() > 20 {
        diagnostics.push(Diagnostic {
            location: path.display().to_string(),
            message: format!(
                "{} more coincident overlapping pairs not listed",
                pairs.len() - 20
            ),
        });
    }
    scene.diagnostics = diagnostics;
    Ok(scene)
}
