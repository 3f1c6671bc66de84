//! Statistics of a global pass, named as in the paper's Tables 1 and 3.

/// Counts, times and memory of a global pass.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GlobalStats {
    /// Input polygons.
    pub input_polygons: usize,
    /// Discontinuity segments handed to the hierarchy (after clipping to
    /// their polygons).
    pub discontinuity_segments: usize,
    /// Directed links between facing polygons (before culling/occlusion).
    pub initial_links: usize,
    /// Active initial links after culling and dropping occluded pairs.
    pub links_after_culling: usize,
    /// Links held by the final hierarchy.
    pub total_links: usize,
    /// Nodes of all trees (roots included).
    pub total_nodes: usize,
    /// Leaf nodes.
    pub leaf_nodes: usize,
    /// Mean depth of the leaves (a root is depth 0).
    pub average_depth: f64,
    /// Refine/solve iterations run.
    pub refinement_iterations: usize,
    /// Gather/push–pull sweeps run in total.
    pub solve_sweeps: usize,
    /// Partially visible links carrying significant light whose visibility
    /// was re-estimated with more rays after refinement.
    pub visibility_resampled: usize,
    /// Estimated remaining error of the last solve (largest leaf change
    /// extrapolated over the Jacobi tail, largest channel).
    pub final_change: f64,
    /// Rays traced building gather rows: the leaves' own visibilities of
    /// their ancestors' partial links and the descent into non-uniform
    /// sources (the solve's main cost where sources are bright and
    /// partly hidden).
    pub row_rays: u64,
    /// True when the last refinement changed nothing and the last solve met
    /// its threshold (false when the iteration limit stopped it).
    pub converged: bool,
    /// Seconds in initial linking (0 when links were given).
    pub seconds_linking: f64,
    /// Seconds building the trees.
    pub seconds_setup: f64,
    /// Seconds refining links.
    pub seconds_refine: f64,
    /// Seconds building gather rows, gathering and push–pull.
    pub seconds_solve: f64,
    /// Seconds of the whole pass.
    pub seconds_total: f64,
    /// Bytes held by the nodes (regions and segments included, links not).
    pub node_bytes: usize,
    /// Bytes held by the links.
    pub link_bytes: usize,
}

impl GlobalStats {
    /// The statistics as (name, value) pairs in table order, for CSV
    /// export and scripts.
    pub fn entries(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("input_polygons", self.input_polygons as f64),
            ("discontinuity_segments", self.discontinuity_segments as f64),
            ("initial_links", self.initial_links as f64),
            ("links_after_culling", self.links_after_culling as f64),
            ("total_links", self.total_links as f64),
            ("total_nodes", self.total_nodes as f64),
            ("leaf_nodes", self.leaf_nodes as f64),
            ("average_depth", self.average_depth),
            ("refinement_iterations", self.refinement_iterations as f64),
            ("solve_sweeps", self.solve_sweeps as f64),
            ("visibility_resampled", self.visibility_resampled as f64),
            ("row_rays", self.row_rays as f64),
            ("final_change", self.final_change),
            ("converged", if self.converged { 1.0 } else { 0.0 }),
            ("seconds_linking", self.seconds_linking),
            ("seconds_setup", self.seconds_setup),
            ("seconds_refine", self.seconds_refine),
            ("seconds_solve", self.seconds_solve),
            ("seconds_total", self.seconds_total),
            ("node_bytes", self.node_bytes as f64),
            ("link_bytes", self.link_bytes as f64),
        ]
    }
}
