//! Shared edges and vertices of the scene: polygons are welded on their
//! vertex positions (within a tolerance relative to the scene size) so that
//! the faces of one closed object know their neighbours. Silhouette tests of
//! the VE and EV wedges need exactly that.

use std::collections::HashMap;

use crate::geom::DVec3;
use crate::scene::{PolygonId, Scene};

/// A welded edge and the polygons it bounds.
#[derive(Clone, Debug)]
pub(crate) struct Edge {
    /// First welded vertex (the smaller index).
    pub a: u32,
    /// Second welded vertex.
    pub b: u32,
    /// Polygons having this edge, in id order.
    pub faces: Vec<PolygonId>,
}

/// A polygon around a welded vertex, with that vertex's two neighbours in
/// the polygon's ring.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Corner {
    /// The polygon.
    pub polygon: PolygonId,
    /// Welded index of the previous vertex of the ring.
    pub prev: u32,
    /// Welded index of the next vertex of the ring.
    pub next: u32,
}

/// Welded vertices, edges and vertex–polygon incidences.
#[derive(Clone, Debug)]
pub(crate) struct Topology {
    /// Welded positions (the first occurrence of each).
    pub vertices: Vec<DVec3>,
    /// Edges sorted by `(a, b)`.
    pub edges: Vec<Edge>,
    /// For each welded vertex, the polygons around it in id order.
    pub corners: Vec<Vec<Corner>>,
}

impl Topology {
    /// Welds every polygon's vertices with cells of `weld` world units.
    pub fn new(scene: &Scene, weld: f64) -> Topology {
        let mut index: HashMap<[i64; 3], u32> = HashMap::new();
        let mut vertices: Vec<DVec3> = Vec::new();
        let mut rings: Vec<Vec<u32>> = Vec::with_capacity(scene.polygons.len());
        for p in &scene.polygons {
            let ring = p
                .vertices
                .iter()
                .map(|&x| {
                    let q = x / weld;
                    let key = [q.x.round() as i64, q.y.round() as i64, q.z.round() as i64];
                    *index.entry(key).or_insert_with(|| {
                        vertices.push(x);
                        (vertices.len() - 1) as u32
                    })
                })
                .collect();
            rings.push(ring);
        }
        let mut edge_map: HashMap<(u32, u32), Vec<PolygonId>> = HashMap::new();
        let mut corners: Vec<Vec<Corner>> = vec![Vec::new(); vertices.len()];
        for (pid, ring) in rings.iter().enumerate() {
            let k = ring.len();
            for i in 0..k {
                let (a, b) = (ring[i], ring[(i + 1) % k]);
                if a != b {
                    edge_map.entry((a.min(b), a.max(b))).or_default().push(pid);
                }
                corners[ring[i] as usize].push(Corner {
                    polygon: pid,
                    prev: ring[(i + k - 1) % k],
                    next: ring[(i + 1) % k],
                });
            }
        }
        let mut edges: Vec<Edge> = edge_map
            .into_iter()
            .map(|((a, b), mut faces)| {
                faces.dedup();
                Edge { a, b, faces }
            })
            .collect();
        edges.sort_unstable_by_key(|e| (e.a, e.b));
        Topology {
            vertices,
            edges,
            corners,
        }
    }
}
