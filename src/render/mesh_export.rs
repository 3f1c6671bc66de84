//! Mesh export for walkthroughs in other tools: a generic display mesh
//! (positions, per-vertex radiosity, triangles; the local pass subdivides
//! its quadratic elements into one) written as glTF binary (`.glb`, vertex
//! colours in `COLOR_0`, `KHR_materials_unlit` so viewers show the baked
//! light as is) or PLY (binary little-endian or ASCII, 8-bit sRGB vertex
//! colours), chosen by extension and written atomically.

use std::collections::BTreeMap;
use std::path::Path;

use gltf_json as json;
use json::validation::Checked::Valid;
use json::validation::USize64;

use super::io::{atomic_write_with, extension};
use super::tonemap::{Tonemap, auto_exposure, srgb8, stops_to_scale};
use crate::control::{Cancelled, Control};
use crate::geom::DVec3;
use crate::scene::Spectrum;

/// File extensions [`save_mesh`] understands.
pub const MESH_EXTENSIONS: [&str; 2] = ["glb", "ply"];

/// Most vertices or triangles exported (u32 indices).
pub const MAX_MESH_ELEMENTS: usize = u32::MAX as usize / 4;

/// A triangle mesh with a radiosity value per vertex, ready for display.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisplayMesh {
    /// World-space vertex positions.
    pub positions: Vec<DVec3>,
    /// Radiosity B per vertex (linear RGB, W/m²); exported as the displayed
    /// radiance B/π after exposure and tone mapping.
    pub radiosity: Vec<Spectrum>,
    /// Vertex indices, counter-clockwise seen from the front.
    pub triangles: Vec<[u32; 3]>,
}

/// How a mesh's radiosity becomes vertex colours.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeshSaveOptions {
    /// Exposure in stops (multiplier `2^exposure` on B/π); `None` maps the
    /// log-average vertex luminance to mid-grey, as for images.
    pub exposure: Option<f64>,
    /// Tone curve applied after exposure.
    pub tonemap: Tonemap,
    /// Write PLY as ASCII instead of binary little-endian.
    pub ply_ascii: bool,
}

/// Why a mesh could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshError {
    /// Unsupported extension.
    #[error(
        "cannot tell the mesh format of {path:?}: extension {ext:?}; expected one of {valid:?}"
    )]
    Extension {
        /// The path.
        path: String,
        /// Its extension.
        ext: String,
        /// Extensions understood.
        valid: &'static [&'static str],
    },
    /// The mesh is inconsistent.
    #[error("invalid display mesh: {0}")]
    Invalid(String),
    /// A non-finite exposure.
    #[error("exposure {0} is not a finite number of stops")]
    Exposure(f64),
    /// Encoding or writing failed.
    #[error("writing {path:?} failed: {message}")]
    Write {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The user cancelled the export ([`save_mesh_with`]).
    #[error(transparent)]
    Cancelled(#[from] Cancelled),
}

/// Vertices or triangles encoded between two checks of the control in
/// [`save_mesh_with`].
const CANCEL_CHECK_ITEMS: usize = 1 << 16;

/// Calls `f` on consecutive ranges of `0..n`, [`CANCEL_CHECK_ITEMS`] long,
/// checking `control` before each.
fn in_chunks(
    n: usize,
    control: &Control,
    mut f: impl FnMut(std::ops::Range<usize>),
) -> Result<(), Cancelled> {
    let mut start = 0;
    while start < n {
        control.check()?;
        let end = n.min(start + CANCEL_CHECK_ITEMS);
        f(start..end);
        start = end;
    }
    Ok(())
}

impl DisplayMesh {
    /// Checks lengths, index ranges and finiteness.
    pub fn validate(&self) -> Result<(), MeshError> {
        let n = self.positions.len();
        if n == 0 || self.triangles.is_empty() {
            return Err(MeshError::Invalid(format!(
                "{n} vertices and {} triangles; expected at least one of each",
                self.triangles.len()
            )));
        }
        if n > MAX_MESH_ELEMENTS || self.triangles.len() > MAX_MESH_ELEMENTS {
            return Err(MeshError::Invalid(format!(
                "more than {MAX_MESH_ELEMENTS} vertices or triangles"
            )));
        }
        if self.radiosity.len() != n {
            return Err(MeshError::Invalid(format!(
                "{} radiosity values for {n} vertices; expected one per vertex",
                self.radiosity.len()
            )));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::Invalid(format!("vertex {i} is not finite")));
        }
        if let Some(i) = self.radiosity.iter().position(|b| !b.is_finite()) {
            return Err(MeshError::Invalid(format!(
                "radiosity of vertex {i} is not finite"
            )));
        }
        if let Some((t, _)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(MeshError::Invalid(format!(
                "triangle {t} refers to a vertex beyond {n}"
            )));
        }
        Ok(())
    }

    /// Display colours per vertex (linear, [0, 1]).
    pub fn colours(&self, options: &MeshSaveOptions) -> Result<Vec<[f32; 3]>, MeshError> {
        let radiance: Vec<[f32; 3]> = self
            .radiosity
            .iter()
            .map(|b| (*b * std::f64::consts::FRAC_1_PI).0.map(|c| c as f32))
            .collect();
        let scale = match options.exposure {
            Some(s) if !s.is_finite() => return Err(MeshError::Exposure(s)),
            Some(s) => stops_to_scale(s),
            None => auto_exposure(&radiance),
        };
        Ok(radiance
            .iter()
            .map(|p| p.map(|c| options.tonemap.apply(f64::from(c) * scale) as f32))
            .collect())
    }
}

/// Writes `mesh` as `.glb` or `.ply` (by extension), atomically.
pub fn save_mesh(
    mesh: &DisplayMesh,
    path: impl AsRef<Path>,
    options: &MeshSaveOptions,
) -> Result<(), MeshError> {
    save_mesh_with(mesh, path, options, &Control::none())
}

/// [`save_mesh`], checking `control` every 65,536 vertices
/// or triangles encoded and between the chunks written (16 Mi triangles as
/// ASCII PLY are 845 MB and take 21 s on 2 cores). Cancelled, it leaves no
/// file behind and the target untouched.
pub fn save_mesh_with(
    mesh: &DisplayMesh,
    path: impl AsRef<Path>,
    options: &MeshSaveOptions,
    control: &Control,
) -> Result<(), MeshError> {
    let path = path.as_ref();
    let shown = path.display().to_string();
    let ext = extension(path);
    if !MESH_EXTENSIONS.contains(&ext.as_str()) {
        return Err(MeshError::Extension {
            path: shown,
            ext,
            valid: &MESH_EXTENSIONS,
        });
    }
    mesh.validate()?;
    control.check()?;
    let colours = mesh.colours(options)?;
    control.check()?;
    let bytes = if ext == "glb" {
        glb_bytes(mesh, &colours, control, &shown)?
    } else if options.ply_ascii {
        ply_ascii(mesh, &colours, control)?
    } else {
        ply_binary(mesh, &colours, control)?
    };
    atomic_write_with(path, &bytes, control).map_err(|e| {
        // Only the write's own stop is a cancellation; a disk that fills
        // after Ctrl-C is still reported as such.
        if e.kind() == std::io::ErrorKind::Interrupted && control.is_cancelled() {
            MeshError::Cancelled(Cancelled)
        } else {
            MeshError::Write {
                path: shown,
                message: e.to_string(),
            }
        }
    })
}

fn ply_header(mesh: &DisplayMesh, format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment penumbra radiosity mesh (sRGB vertex colours of B/pi)\n\
         element vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    )
}

fn ply_ascii(
    mesh: &DisplayMesh,
    colours: &[[f32; 3]],
    control: &Control,
) -> Result<Vec<u8>, Cancelled> {
    use std::fmt::Write;
    let mut s = ply_header(mesh, "ascii");
    in_chunks(mesh.positions.len(), control, |r| {
        for (p, c) in mesh.positions[r.clone()].iter().zip(&colours[r]) {
            let c = c.map(|v| srgb8(f64::from(v)));
            let _ = writeln!(
                s,
                "{} {} {} {} {} {}",
                p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]
            );
        }
    })?;
    in_chunks(mesh.triangles.len(), control, |r| {
        for t in &mesh.triangles[r] {
            let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
        }
    })?;
    Ok(s.into_bytes())
}

fn ply_binary(
    mesh: &DisplayMesh,
    colours: &[[f32; 3]],
    control: &Control,
) -> Result<Vec<u8>, Cancelled> {
    let mut out = ply_header(mesh, "binary_little_endian").into_bytes();
    out.reserve(mesh.positions.len() * 15 + mesh.triangles.len() * 13);
    in_chunks(mesh.positions.len(), control, |r| {
        for (p, c) in mesh.positions[r.clone()].iter().zip(&colours[r]) {
            for v in [p.x, p.y, p.z] {
                out.extend_from_slice(&(v as f32).to_le_bytes());
            }
            out.extend(c.map(|v| srgb8(f64::from(v))));
        }
    })?;
    in_chunks(mesh.triangles.len(), control, |r| {
        for t in &mesh.triangles[r] {
            out.push(3);
            for &i in t {
                out.extend_from_slice(&i.to_le_bytes());
            }
        }
    })?;
    Ok(out)
}

fn accessor(
    view: json::Index<json::buffer::View>,
    count: usize,
    component: json::accessor::ComponentType,
    type_: json::accessor::Type,
    bounds: Option<([f32; 3], [f32; 3])>,
) -> json::Accessor {
    json::Accessor {
        buffer_view: Some(view),
        byte_offset: Some(USize64(0)),
        count: USize64(count as u64),
        component_type: Valid(json::accessor::GenericComponentType(component)),
        extensions: None,
        extras: Default::default(),
        type_: Valid(type_),
        min: bounds.map(|b| json::Value::from(b.0.to_vec())),
        max: bounds.map(|b| json::Value::from(b.1.to_vec())),
        name: None,
        normalized: false,
        sparse: None,
    }
}

/// The material extension block holding only `KHR_materials_unlit`, built
/// field by field because other gltf-json features may add fields.
#[allow(clippy::field_reassign_with_default)]
fn unlit_extension() -> json::extensions::material::Material {
    let mut m = json::extensions::material::Material::default();
    m.unlit = Some(json::extensions::material::Unlit {});
    m
}

/// The GLB container: header, JSON chunk (space padded), BIN chunk (zero
/// padded), every chunk 4-byte aligned. `shown` names the file in errors.
fn glb_bytes(
    mesh: &DisplayMesh,
    colours: &[[f32; 3]],
    control: &Control,
    shown: &str,
) -> Result<Vec<u8>, MeshError> {
    let failed = |message: String| MeshError::Write {
        path: shown.to_string(),
        message,
    };
    let n = mesh.positions.len();
    let mut bin: Vec<u8> = Vec::with_capacity(n * 24 + mesh.triangles.len() * 12);
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    in_chunks(n, control, |r| {
        for p in &mesh.positions[r] {
            let q = [p.x as f32, p.y as f32, p.z as f32];
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
                bin.extend_from_slice(&q[k].to_le_bytes());
            }
        }
    })?;
    let colour_offset = bin.len();
    in_chunks(colours.len(), control, |r| {
        for c in &colours[r] {
            for v in c {
                bin.extend_from_slice(&v.to_le_bytes());
            }
        }
    })?;
    let index_offset = bin.len();
    in_chunks(mesh.triangles.len(), control, |r| {
        for t in &mesh.triangles[r] {
            for i in t {
                bin.extend_from_slice(&i.to_le_bytes());
            }
        }
    })?;

    let bin_len = bin.len();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }

    let mut root = json::Root {
        asset: json::Asset {
            generator: Some(format!("penumbra {}", env!("CARGO_PKG_VERSION"))),
            ..json::Asset::default()
        },
        extensions_used: vec!["KHR_materials_unlit".to_string()],
        ..Default::default()
    };
    let buffer = root.push(json::Buffer {
        byte_length: USize64(bin_len as u64),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    let view = |root: &mut json::Root, offset: usize, len: usize, target| {
        root.push(json::buffer::View {
            buffer,
            byte_length: USize64(len as u64),
            byte_offset: Some(USize64(offset as u64)),
            byte_stride: None,
            name: None,
            target: Some(Valid(target)),
            extensions: None,
            extras: Default::default(),
        })
    };
    use json::accessor::{ComponentType as C, Type as T};
    use json::buffer::Target;
    let pv = view(&mut root, 0, colour_offset, Target::ArrayBuffer);
    let cv = view(
        &mut root,
        colour_offset,
        index_offset - colour_offset,
        Target::ArrayBuffer,
    );
    let iv = view(
        &mut root,
        index_offset,
        bin_len - index_offset,
        Target::ElementArrayBuffer,
    );
    let positions = root.push(accessor(pv, n, C::F32, T::Vec3, Some((lo, hi))));
    let colour_acc = root.push(accessor(cv, n, C::F32, T::Vec3, None));
    let indices = root.push(accessor(
        iv,
        mesh.triangles.len() * 3,
        C::U32,
        T::Scalar,
        None,
    ));
    let unlit = unlit_extension();
    let material = root.push(json::Material {
        pbr_metallic_roughness: json::material::PbrMetallicRoughness {
            metallic_factor: json::material::StrengthFactor(0.0),
            ..Default::default()
        },
        extensions: Some(unlit),
        ..Default::default()
    });
    let mut attributes = BTreeMap::new();
    attributes.insert(Valid(json::mesh::Semantic::Positions), positions);
    attributes.insert(Valid(json::mesh::Semantic::Colors(0)), colour_acc);
    let gmesh = root.push(json::Mesh {
        extensions: None,
        extras: Default::default(),
        name: Some("radiosity".to_string()),
        primitives: vec![json::mesh::Primitive {
            attributes,
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }],
        weights: None,
    });
    let node = root.push(json::Node {
        mesh: Some(gmesh),
        ..Default::default()
    });
    root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: vec![node],
    });
    root.scene = Some(json::Index::new(0));

    let mut js = root.to_vec().map_err(|e| failed(e.to_string()))?;
    while !js.len().is_multiple_of(4) {
        js.push(b' ');
    }
    let total = 12 + 8 + js.len() + 8 + bin.len();
    let total =
        u32::try_from(total).map_err(|_| failed("the mesh exceeds the 4 GiB GLB limit".into()))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(js.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&js);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    Ok(out)
}
