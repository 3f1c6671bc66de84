//! Quadratic (P2 Lagrange) elements over a [`PolygonMesh`] (paper §6): six
//! values per triangle — its corners and edge midpoints — shared with the
//! neighbours across every edge except D0 edges, where each side keeps its
//! own values. The interpolant is therefore C0 everywhere except across D0
//! edges, where the true radiosity jumps.
//!
//! Node values come from a shading callback `Fn(DVec2, SideHint) ->
//! Spectrum`. A node on a D0 edge belongs to one side only; its
//! [`SideHint`] names a triangle of that side and gives a point nudged a
//! tiny relative distance into it, so the callback can evaluate the limit
//! from that side (e.g. trace visibility from the nudged point).

use super::mesh::{EdgeClass, PolygonMesh};
use crate::geom::DVec2;
use crate::scene::Spectrum;
use rayon::prelude::*;

/// Which side of the mesh a node value is taken from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SideHint {
    /// A triangle holding the node on the side the value is for.
    pub triangle: u32,
    /// A point strictly inside `triangle`, a tiny relative distance (1e-7 of
    /// the way to its centroid) from the node.
    pub interior: DVec2,
    /// True when the node lies on a D0 edge, so that the two sides differ
    /// and a shading callback should evaluate at `interior` (or otherwise
    /// on `triangle`'s side) rather than exactly at the node.
    pub on_d0: bool,
}

/// One interpolation node: where it is and which side it stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    /// Position in the polygon's frame.
    pub point: DVec2,
    /// The side the value is taken from.
    pub hint: SideHint,
}

/// How the P2 nodes of a mesh are shared between its triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeLayout {
    /// The distinct nodes.
    pub nodes: Vec<Node>,
    /// Per triangle: its three corners, then the midpoints of its edges 0
    /// (corner 0 → 1), 1 (1 → 2) and 2 (2 → 0), as indices into `nodes`.
    pub element_nodes: Vec<[u32; 6]>,
}

/// Relative nudge of side hints into their triangle.
const NUDGE: f64 = 1e-7;

impl NodeLayout {
    /// The P2 nodes of `mesh`: corners and midpoints shared across every
    /// edge that is not D0, duplicated per side across D0 edges (corners
    /// are grouped into fans of triangles connected without crossing a D0
    /// edge).
    pub fn new(mesh: &PolygonMesh) -> NodeLayout {
        let nt = mesh.triangles.len();
        // Union-find over corners (3t + i).
        let mut parent: Vec<u32> = (0..(3 * nt) as u32).collect();
        fn find(p: &mut [u32], mut i: u32) -> u32 {
            while p[i as usize] != i {
                p[i as usize] = p[p[i as usize] as usize];
                i = p[i as usize];
            }
            i
        }
        let corner_of = |t: usize, v: u32| -> usize {
            let tri = mesh.triangles[t];
            (0..3).find(|&k| tri[k] == v).unwrap_or(0)
        };
        // Which neighbour edge index faces back at (t, i).
        let back_edge = |t: usize, u: usize| -> usize {
            (0..3)
                .find(|&j| mesh.neighbors[u][j] == Some(t as u32))
                .unwrap_or(0)
        };
        let mut vertex_on_d0 = vec![false; mesh.vertices.len()];
        for t in 0..nt {
            let tri = mesh.triangles[t];
            for i in 0..3 {
                let (a, b) = (tri[i], tri[(i + 1) % 3]);
                if mesh.edge_class[t][i] == EdgeClass::D0 {
                    vertex_on_d0[a as usize] = true;
                    vertex_on_d0[b as usize] = true;
                    continue;
                }
                let Some(u) = mesh.neighbors[t][i] else {
                    continue;
                };
                let u = u as usize;
                if mesh.edge_class[u][back_edge(t, u)] == EdgeClass::D0 {
                    continue;
                }
                for v in [a, b] {
                    let x = find(&mut parent, (3 * t + i_of(tri, v)) as u32);
                    let y = find(&mut parent, (3 * u + corner_of(u, v)) as u32);
                    if x != y {
                        // Keep the smallest corner as the root, so the node
                        // order and hints do not depend on union order.
                        let (lo, hi) = (x.min(y), x.max(y));
                        parent[hi as usize] = lo;
                    }
                }
            }
        }
        let centroid = |t: usize| {
            let p = mesh.triangle_points(t);
            (p[0] + p[1] + p[2]) / 3.0
        };
        let hint_at = |p: DVec2, t: usize, on_d0: bool| SideHint {
            triangle: t as u32,
            interior: p + (centroid(t) - p) * NUDGE,
            on_d0,
        };
        let mut nodes: Vec<Node> = Vec::new();
        let mut element_nodes = vec![[u32::MAX; 6]; nt];
        let mut root_node: Vec<u32> = vec![u32::MAX; 3 * nt];
        for t in 0..nt {
            let tri = mesh.triangles[t];
            for i in 0..3 {
                let r = find(&mut parent, (3 * t + i) as u32) as usize;
                if root_node[r] == u32::MAX {
                    // The root is the group's smallest corner, i.e. this one
                    // when first met in triangle order.
                    let p = mesh.vertices[tri[i] as usize];
                    nodes.push(Node {
                        point: p,
                        hint: hint_at(p, t, vertex_on_d0[tri[i] as usize]),
                    });
                    root_node[r] = (nodes.len() - 1) as u32;
                }
                element_nodes[t][i] = root_node[r];
            }
            for i in 0..3 {
                let shared = match mesh.neighbors[t][i] {
                    Some(u) if mesh.edge_class[t][i] != EdgeClass::D0 && (u as usize) < t => {
                        let u = u as usize;
                        let j = back_edge(t, u);
                        (mesh.edge_class[u][j] != EdgeClass::D0).then_some(element_nodes[u][3 + j])
                    }
                    _ => None,
                };
                element_nodes[t][3 + i] = match shared {
                    Some(n) => n,
                    None => {
                        let p = 0.5
                            * (mesh.vertices[tri[i] as usize]
                                + mesh.vertices[tri[(i + 1) % 3] as usize]);
                        nodes.push(Node {
                            point: p,
                            hint: hint_at(p, t, mesh.edge_class[t][i] == EdgeClass::D0),
                        });
                        (nodes.len() - 1) as u32
                    }
                };
            }
        }
        NodeLayout {
            nodes,
            element_nodes,
        }
    }
}

fn i_of(tri: [u32; 3], v: u32) -> usize {
    (0..3).find(|&k| tri[k] == v).unwrap_or(0)
}

/// The six P2 Lagrange shape functions at barycentric coordinates `b`:
/// corners λᵢ(2λᵢ − 1), then edge midpoints 4λᵢλᵢ₊₁ for edges 0, 1, 2.
#[inline]
pub fn p2_shape(b: [f64; 3]) -> [f64; 6] {
    [
        b[0] * (2.0 * b[0] - 1.0),
        b[1] * (2.0 * b[1] - 1.0),
        b[2] * (2.0 * b[2] - 1.0),
        4.0 * b[0] * b[1],
        4.0 * b[1] * b[2],
        4.0 * b[2] * b[0],
    ]
}

/// A piecewise-quadratic function over a mesh: node values on a
/// [`NodeLayout`].
#[derive(Clone, Debug, PartialEq)]
pub struct QuadraticField {
    /// The node sharing.
    pub layout: NodeLayout,
    /// One value per node of `layout`.
    pub values: Vec<Spectrum>,
}

impl QuadraticField {
    /// Evaluates `shade` at every node of `mesh` (in parallel; the result is
    /// identical for any thread count since each value is computed alone and
    /// collected in node order).
    pub fn build<F>(mesh: &PolygonMesh, shade: F) -> QuadraticField
    where
        F: Fn(DVec2, SideHint) -> Spectrum + Sync,
    {
        let layout = NodeLayout::new(mesh);
        let values = layout
            .nodes
            .par_iter()
            .map(|n| shade(n.point, n.hint))
            .collect();
        QuadraticField { layout, values }
    }

    /// The six values of triangle `t` (corners, then edge midpoints).
    pub fn element(&self, t: usize) -> [Spectrum; 6] {
        self.layout.element_nodes[t].map(|i| self.values[i as usize])
    }

    /// The interpolant in triangle `t` at barycentric coordinates `bary`.
    #[inline]
    pub fn eval(&self, t: usize, bary: [f64; 3]) -> Spectrum {
        let w = p2_shape(bary);
        let ids = &self.layout.element_nodes[t];
        let mut s = Spectrum::ZERO;
        for k in 0..6 {
            s += self.values[ids[k] as usize] * w[k];
        }
        s
    }

    /// The interpolant at point `p` of `mesh` (the mesh this field was built
    /// on), or `None` outside it. On a D0 edge the value of one side is
    /// returned; use [`QuadraticField::eval`] with a chosen triangle to pick.
    pub fn eval_at(&self, mesh: &PolygonMesh, p: DVec2) -> Option<Spectrum> {
        mesh.locate(p).map(|(t, b)| self.eval(t, b))
    }
}
