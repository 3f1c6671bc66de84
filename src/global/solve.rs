//! Gathering and push–pull (paper §2, after Hanrahan et al.), with
//! leaf-consistent form factors.
//!
//! Every link lives on some node A and carries F_A,S, the form factor
//! averaged over A. Plain hierarchical radiosity gathers F_A,S·V·B_S at A
//! and pushes the result down unchanged, so a leaf L under A receives A's
//! average; summed over the links on L's path those averages come from
//! different regions and need not add up to the form factors seen from L
//! (in a closed furnace the row sums drift by several per cent at
//! tolerance 0.05). Here each leaf gathers itself: for every link on its
//! root-to-leaf path the point form factor to the link's source is averaged
//! over the leaf (degree-2 rule, [`polygon_mean`]) and multiplied by the
//! link's visibility. The links and their refinement stay those of the
//! paper; only the weights are evaluated on the leaf, so the leaf's row sums
//! are those of its own region (1 in a closed scene) and energy is still
//! conserved (the leaf weights integrate to the link's F over A).
//!
//! # Non-uniform sources
//!
//! A link gathers its source node's *area* average, but a receiver sees
//! the source's parts weighted by its kernel and visibility: a lamp above a
//! floor faces the floor's bright spot, a ceiling behind a box cannot see
//! the box's shadow on the floor. Within the tolerance the refinement
//! accepts, these correlations were a systematic deficit (a lamp receiving
//! 40 % less than traced rays say; 1.8 % of the power missing in a median
//! random room). So a row term whose source still varies, c·(B_max −
//! B_min) > [`SOURCE_DESCENT`]·ε, is split over the source's children in
//! proportion to their point form factors averaged over the leaf (times
//! their ray visibility when the link is partial), recursively. The term's
//! coefficient c is kept, so uniform sources and the node-level balance
//! are unchanged; only which radiosity it multiplies moves. A partial link
//! held by an ancestor is, above the same threshold, gathered through the
//! leaf's own ray visibility rather than the ancestor's average. The local
//! pass descends in the same way ([`crate::local`], method B).
//!
//! The threshold gauges the irradiance c·B a term brings, not the
//! radiosity ρ·c·B it makes: a dark receiver shows little of an error in
//! its irradiance, but absorbs (1 − ρ) of it, and the energy balance is
//! made of those absorptions. Gauged by ρ, a wall of ρ = 0.16 kept its
//! whole-source averages and gathered 4 % less than traced rays (soak seed
//! 30, 1.2 % of the scene's power).
//!
//! # Energy
//!
//! Thresholds on irradiance alone let large receivers keep coarse terms
//! whose errors, each small, share a sign and add up over a scene (the
//! parts of a source a receiver sees are the lit ones). So a term is also
//! refined by the power it brings, the receiving leaf's area times its
//! irradiance, against the scene's emitted power ([`ENERGY_DESCENT`]), and
//! the terms that carry the most power get more rays and the adaptive rule
//! for their shares ([`DESCENT_POWER`]). Over the soak's 500 random scenes
//! at the low preset this took the scenes within 1 % of the traced energy
//! balance from 434 to 498 (median error 0.39 % → 0.18 %), for 1.7× the
//! soak's time and no measurable time on the gallery, whose leaves are
//! small.
//!
//! The coefficients are built once per solve ([`leaf_rows`]); a sweep is then
//! a sparse product (Jacobi: every leaf reads the previous sweep's source
//! radiosities, so the order of polygons does not matter), followed by a
//! pull of area-weighted averages up each tree.

use super::link::{Link, NodeIndex, NodeRef};
use super::node::Tree;
use super::refine::Snapshot;
use crate::formfactor::{
    VisNode, Visibility, centroid3, node_to_node, point_polygon, polygon_mean, ray_visibility,
    seed_from, separated_by,
};
use crate::geom::DVec3;
use crate::scene::{PolygonId, Spectrum};
use crate::trace::Tracer;
use std::sync::atomic::{AtomicU64, Ordering};

/// A row term is split over its source's children when c·(B_max − B_min)
/// exceeds this fraction of ε (see the module doc). At 0.05 the open box's
/// floor tiles still gathered 2–10 % too little from the walls; at 0.01,
/// 1–5 %, for 0.1 s more on the gallery.
pub const SOURCE_DESCENT: f64 = 0.01;

/// Rays per child when a partially visible term descends, at least.
const DESCENT_RAYS: u32 = 8;

/// Rays per child at most, for the terms that carry the most power. At
/// 128 a floor left as one 8 m² leaf gathered 4 % too much of the light of
/// the wall beside it, 80 leaves, its term 15 % of the emitted power (soak
/// seed 332: 1.06 % over in all; at 1024, 0.5 % on that term, and no
/// measurable time over seeds 0..80).
const MAX_DESCENT_RAYS: u32 = 1024;

/// The power (leaf area × c·share·B_max of the part's parent) at which a
/// descending term gets more than [`DESCENT_RAYS`] rays per child, as a
/// fraction of the emitted power. The error of a part's weight goes as
/// 1/√rays, so rays grow as the square of the power above it: a term
/// carrying 4× this fraction gets 16× the rays, and its noise, measured
/// in the scene's power, stays that of a term at the fraction.
const DESCENT_POWER: f64 = 1e-3;

/// Rays per leaf visibility estimate of an ancestor's partial link, at
/// least.
const LEAF_RAYS: u32 = 32;

/// Rays per leaf visibility estimate at most. A floor left as one 3.5 m²
/// leaf, half in a box's shadow, gathered 16 % too much of a lamp's light
/// through its 32 rays (soak seed 55: 1 % of the emitted power); a 10 m²
/// floor leaf's V of a lamp came out 0.225 against 0.253 from 1024 (seed
/// 424: 0.75 % of the emitted power).
const MAX_LEAF_RAYS: u32 = 4096;

/// A row term is also split when the power it could misplace, the
/// receiving leaf's area × c·(B_max − B_min), exceeds this fraction of
/// the emitted power. The irradiance threshold alone let many small
/// terms keep whole-source averages on large receivers, and their errors
/// share a sign: the parts of a source a receiver sees are the lit ones
/// (a rug half under a wall, seen through the room by the far wall), so
/// seed after seed of the soak gathered 1–1.3 % too little.
const ENERGY_DESCENT: f64 = 1e-5;

/// How rows descend non-uniform sources.
#[derive(Clone, Copy)]
pub(crate) struct Descent<'a> {
    pub tracer: &'a Tracer,
    /// Rays traced for rows so far (reported as `GlobalStats::row_rays`).
    rays: &'a AtomicU64,
    /// Absolute threshold on c·(B_max − B_min); infinite: never descend.
    threshold: f64,
    /// Absolute threshold on the power a term could misplace
    /// ([`ENERGY_DESCENT`] of the emitted power); infinite: never descend.
    power_threshold: f64,
    /// The power above which a term gets more than [`DESCENT_RAYS`] rays
    /// per child ([`DESCENT_POWER`] of the emitted power).
    rays_power: f64,
}

impl<'a> Descent<'a> {
    /// Descends terms above `threshold` (an irradiance) and terms that
    /// carry enough of `emitted_power` (the scene's, largest channel).
    pub fn new(
        tracer: &'a Tracer,
        rays: &'a AtomicU64,
        threshold: f64,
        emitted_power: f64,
    ) -> Descent<'a> {
        Descent {
            tracer,
            rays,
            threshold,
            power_threshold: ENERGY_DESCENT * emitted_power,
            rays_power: DESCENT_POWER * emitted_power,
        }
    }

    /// Never descends: every term gathers its source's average. Terms that
    /// carry enough of `emitted_power` still get accurate factors (rows
    /// built now are kept while their tree does not change).
    pub fn never(tracer: &'a Tracer, rays: &'a AtomicU64, emitted_power: f64) -> Descent<'a> {
        Descent {
            tracer,
            rays,
            threshold: f64::INFINITY,
            power_threshold: f64::INFINITY,
            rays_power: DESCENT_POWER * emitted_power,
        }
    }

    /// Whether a term of irradiance `irradiance` on a leaf of area `area`
    /// matters enough to be refined.
    fn exceeds(&self, irradiance: f64, area: f64) -> bool {
        irradiance > self.threshold || area * irradiance > self.power_threshold
    }

    /// Whether a term bringing `power` to the receiving leaf carries
    /// enough of the emitted power for more rays and finer quadrature.
    fn significant(&self, power: f64) -> bool {
        self.rays_power > 0.0 && power > self.rays_power
    }

    /// Rays for an estimate of a term bringing `power` to the receiving
    /// leaf: `base`, times the square of the power above the significance
    /// threshold, up to `max`.
    fn rays_for(&self, power: f64, base: u32, max: u32) -> u32 {
        if !self.significant(power) {
            return base;
        }
        let ratio = power / self.rays_power;
        let rays = f64::from(base) * ratio * ratio;
        rays.min(f64::from(max)) as u32
    }
}

/// The largest distance of a vertex of `points` from the first (at least
/// the smallest positive number): the scale of the plane tests' tolerances.
fn extent(points: &[DVec3]) -> f64 {
    points
        .iter()
        .map(|&p| (p - points[0]).length())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE)
}

/// Whether a vertex of `points` lies on (or behind) the plane through
/// `origin` with normal `normal`, relative to the polygon's extent.
fn touches_plane(points: &[DVec3], origin: DVec3, normal: DVec3) -> bool {
    let eps = 1e-9 * extent(points);
    points.iter().any(|&p| (p - origin).dot(normal) <= eps)
}

/// Whether the plane through `origin` with normal `normal` cuts through
/// `points` (vertices on both sides, beyond a tolerance relative to their
/// extent): a polygon piercing another, not one sharing an edge with it.
fn pierces_plane(points: &[DVec3], origin: DVec3, normal: DVec3) -> bool {
    let eps = 1e-6 * extent(points);
    let side = |p: DVec3| (p - origin).dot(normal);
    points.iter().any(|&p| side(p) < -eps) && points.iter().any(|&p| side(p) > eps)
}

/// One leaf's gather: B_leaf = E + ρ Σ coefficient · B_source.
///
/// Each coefficient is a geometric factor times the visibility of the link
/// it came from; `origins` remembers which link (node, index) and the
/// factor, so a change of visibility alone ([`refresh_visibility`]) does
/// not recompute the factors, which is most of the cost of a row.
#[derive(Clone, Debug)]
pub(crate) struct LeafRow {
    pub leaf: NodeIndex,
    pub terms: Vec<(NodeRef, f64)>,
    origins: Vec<Origin>,
    /// The (source node, share) parts of every origin, `Origin::parts`
    /// indexing into it; the shares of one origin add up to 1 (to the
    /// source's exposed fraction for a fully visible link, see `descend`).
    parts: Vec<(NodeRef, f64)>,
}

/// One link's contribution to a row.
#[derive(Clone, Copy, Debug)]
struct Origin {
    /// Node holding the link and the link's index there.
    node: NodeIndex,
    link: u32,
    /// Geometric factor (the link's F evaluated on the leaf).
    f: f64,
    /// The leaf's own visibility of the source when the link is partial
    /// and held by an ancestor (else the link's V is used).
    v: Option<f64>,
    /// The ray estimate behind `v`, before the exposed-part correction:
    /// kept so that [`redescend`] reuses it instead of tracing the same
    /// rays again (same seed) when it would ask for no more.
    seen: Option<Seen>,
    /// Range of `LeafRow::parts`.
    parts: (u32, u32),
}

/// A leaf's ray estimate of the fraction of a source it sees.
#[derive(Clone, Copy, Debug)]
struct Seen {
    /// The source node the rays were aimed at (with the leaf, the seed).
    source: NodeRef,
    fraction: f64,
    rays: u32,
}

/// How many origins [`leaf_rows`] makes for `tree`: every leaf gathers
/// each link of its ancestors and its own, so a root holding 1,000 links
/// over a million leaves is 1e9 (40 GB). Counted in O(nodes) before the
/// rows are built.
pub(crate) fn row_entries(tree: &Tree) -> usize {
    let mut total = 0usize;
    let mut stack: Vec<(NodeIndex, usize)> = vec![(0, 0)];
    while let Some((i, above)) = stack.pop() {
        let Some(n) = tree.nodes.get(i as usize) else {
            continue;
        };
        let here = above + n.links.len();
        match n.children {
            Some([l, r]) => {
                stack.push((r, here));
                stack.push((l, here));
            }
            None => total = total.saturating_add(here),
        }
    }
    total
}

/// The gather rows of every leaf of `tree` (none carry terms when the
/// polygon reflects nothing).
pub(crate) fn leaf_rows(
    tree: &Tree,
    rho: Spectrum,
    snapshot: &Snapshot,
    descent: Descent<'_>,
) -> Vec<LeafRow> {
    let reflects = rho.max_channel() > 0.0;
    let normal = tree.frame.n;
    let mut rows = Vec::new();
    // Links on the current path: (node holding it, its index there).
    let mut path: Vec<(NodeIndex, u32)> = Vec::new();
    // (node, number of ancestor links above it)
    let mut stack: Vec<(NodeIndex, usize)> = vec![(0, 0)];
    while let Some((i, above)) = stack.pop() {
        path.truncate(above);
        let n = &tree.nodes[i as usize];
        if let Some([l, r]) = n.children {
            path.extend((0..n.links.len() as u32).map(|k| (i, k)));
            stack.push((r, path.len()));
            stack.push((l, path.len()));
            continue;
        }
        let mut row = LeafRow {
            leaf: i,
            terms: Vec::new(),
            origins: Vec::new(),
            parts: Vec::new(),
        };
        if reflects && !n.is_covered() {
            let outline = tree.world_outline(i);
            let centre = centroid3(&outline);
            let origin = |node: NodeIndex, link: u32, f: f64| Origin {
                node,
                link,
                f,
                v: None,
                seen: None,
                parts: (0, 0),
            };
            row.origins.reserve(path.len() + n.links.len());
            for &(a, k) in &path {
                let link = &tree.nodes[a as usize].links[k as usize];
                if !may_transfer(link) {
                    continue;
                }
                let f = leaf_factor(&outline, centre, normal, n.area, link, snapshot, descent);
                if f > 0.0 {
                    row.origins.push(origin(a, k, f));
                }
            }
            for (k, link) in n.links.iter().enumerate() {
                if may_transfer(link) && link.f > 0.0 {
                    row.origins.push(origin(i, k as u32, link.f));
                }
            }
            // Also fills the terms.
            fill_parts(tree, &mut row, &outline, snapshot, descent);
        }
        rows.push(row);
    }
    rows
}

/// Adds to `rows` the origins of links that could carry nothing when the
/// rows were built and now can (`links`: node holding the link, its
/// index): the links resampling found visible after all. Only their
/// factors are computed; parts and terms wait for [`redescend`].
pub(crate) fn add_origins(
    tree: &Tree,
    rows: &mut [LeafRow],
    links: &[(NodeIndex, u32)],
    snapshot: &Snapshot,
    descent: Descent<'_>,
) {
    let normal = tree.frame.n;
    for row in rows {
        if tree.nodes[row.leaf as usize].is_covered() {
            continue;
        }
        let outline = tree.world_outline(row.leaf);
        let centre = centroid3(&outline);
        for &(a, k) in links {
            if !tree.is_under(row.leaf, a) {
                continue;
            }
            let link = &tree.nodes[a as usize].links[k as usize];
            let f = if a == row.leaf {
                link.f
            } else {
                let area = tree.nodes[row.leaf as usize].area;
                leaf_factor(&outline, centre, normal, area, link, snapshot, descent)
            };
            if f > 0.0 {
                row.origins.push(Origin {
                    node: a,
                    link: k,
                    f,
                    v: None,
                    seen: None,
                    parts: (0, 0),
                });
            }
        }
    }
}

/// The leaf visibilities of `rows` (see [`leaf_visibility`]) as sorted
/// ((leaf, node holding the link, link index), V) entries.
pub(crate) fn leaf_visibilities(rows: &[LeafRow]) -> Vec<super::LeafVisibility> {
    let mut out: Vec<_> = rows
        .iter()
        .flat_map(|r| {
            r.origins
                .iter()
                .filter_map(move |o| o.v.map(|v| ((r.leaf, o.node, o.link), v)))
        })
        .collect();
    out.sort_by_key(|&(k, _)| k);
    out
}

/// Recomputes the source parts (and leaf visibilities) of every row from
/// the radiosities in `snapshot`, keeping the geometric factors: rows
/// cached since an early iteration descended sources that were still dark.
pub(crate) fn redescend(
    tree: &Tree,
    rho: Spectrum,
    rows: &mut [LeafRow],
    snapshot: &Snapshot,
    descent: Descent<'_>,
) {
    if rho.max_channel() <= 0.0 {
        return;
    }
    for row in rows {
        let outline = tree.world_outline(row.leaf);
        fill_parts(tree, row, &outline, snapshot, descent);
    }
}

/// Fills the parts and own visibilities of `row`'s origins, then its terms.
fn fill_parts(
    tree: &Tree,
    row: &mut LeafRow,
    outline: &[DVec3],
    snapshot: &Snapshot,
    descent: Descent<'_>,
) {
    let i = row.leaf;
    let receiver = ReceiverLeaf {
        node: NodeRef {
            polygon: tree.polygon,
            node: i,
        },
        area: tree.nodes[i as usize].area,
        outline,
        centre: centroid3(outline),
        normal: tree.frame.n,
    };
    row.parts.clear();
    for o in &mut row.origins {
        let link = &tree.nodes[o.node as usize].links[o.link as usize];
        o.v = if o.node != i {
            let seen = leaf_visibility(&receiver, link, o.f, snapshot, descent, o.seen);
            o.seen = seen.or(o.seen);
            // Over the leaf's exposed part, like a held link's V.
            seen.map(|s| tree.nodes[i as usize].exposed_visibility(s.fraction))
        } else {
            None
        };
        let start = row.parts.len() as u32;
        let c = o.f * origin_visibility(tree, o, link);
        descend(&receiver, link, c, snapshot, descent, &mut row.parts);
        o.parts = (start, row.parts.len() as u32);
    }
    fill_terms(tree, row);
}

/// The visibility an origin's term uses: the leaf's own estimate if it
/// has one (over its exposed part, see `fill_parts`), else the link's V,
/// over the exposed part of the node holding the link when a polygon lying
/// face to face on it covers some of it (the covered part sees nothing,
/// and no leaf of the exposed part gathers for it; see `Tree::split_around`
/// and `Tree::cover_by_area`).
fn origin_visibility(tree: &Tree, o: &Origin, link: &Link) -> f64 {
    if let Some(v) = o.v {
        return v;
    }
    tree.nodes[o.node as usize].exposed_visibility(link.v)
}

/// Whether a link can carry light now or after its visibility is
/// re-estimated (partial links keep their term even at V = 0).
fn may_transfer(link: &Link) -> bool {
    link.f_max > 0.0 && (link.v > 0.0 || link.visibility == Visibility::Partial)
}

fn fill_terms(tree: &Tree, row: &mut LeafRow) {
    row.terms.clear();
    for o in &row.origins {
        let link = &tree.nodes[o.node as usize].links[o.link as usize];
        let c = o.f * origin_visibility(tree, o, link);
        let parts = &row.parts[o.parts.0 as usize..o.parts.1 as usize];
        row.terms
            .extend(parts.iter().map(|&(source, share)| (source, c * share)));
    }
}

/// The receiving leaf a row is built for.
struct ReceiverLeaf<'a> {
    node: NodeRef,
    area: f64,
    outline: &'a [DVec3],
    centre: DVec3,
    normal: DVec3,
}

impl ReceiverLeaf<'_> {
    /// The kernel-weighted fraction of `rays` rays from the leaf to a part
    /// of polygon `polygon` (`outline`, `normal`) that get through.
    fn seen_fraction(
        &self,
        descent: Descent<'_>,
        polygon: PolygonId,
        outline: &[DVec3],
        normal: DVec3,
        rays: u32,
        seed: u64,
    ) -> f64 {
        // One add per estimate, not per ray: estimates are 8+ rays.
        descent.rays.fetch_add(u64::from(rays), Ordering::Relaxed);
        ray_visibility(
            descent.tracer,
            VisNode {
                polygon: self.node.polygon,
                outline: self.outline,
                normal: self.normal,
            },
            VisNode {
                polygon,
                outline,
                normal,
            },
            rays,
            seed,
        )
        .fraction(rays)
    }
}

/// The point form factor from a leaf (`outline`, `centre`, `normal`) to a
/// source outline, averaged over the leaf.
fn mean_factor(
    outline: &[DVec3],
    centre: DVec3,
    normal: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
) -> f64 {
    if separated_by(outline, centre, source, 25.0) {
        // Far: the centroid rule (degree 1, error ~ (radius/gap)²: 25 radii
        // keep it near 1e-4).
        point_polygon(centre, normal, source, source_normal)
    } else if touches_plane(outline, source[0], source_normal) {
        // Next to a shared edge or contact the factor is not smooth over
        // the leaf: the graded adaptive rule.
        node_to_node(outline, normal, source, source_normal).f
    } else {
        polygon_mean(outline, normal, |x| {
            point_polygon(x, normal, source, source_normal)
        })
    }
}

/// The mean point form factor from a leaf (`outline`, `centre`, `normal`,
/// `area`) to the source of `link`, held by one of its ancestors: by the
/// graded adaptive rule when near and the term would carry a significant
/// part of the emitted power. The degree-2 rule was 6 % low on a 2 m²
/// floor leaf under a lamp whose link its parent holds (soak seed 332).
fn leaf_factor(
    outline: &[DVec3],
    centre: DVec3,
    normal: DVec3,
    area: f64,
    link: &Link,
    snapshot: &Snapshot,
    descent: Descent<'_>,
) -> f64 {
    let src = snapshot.view(link.source);
    let sn = snapshot.normals[link.source.polygon];
    let f = mean_factor(outline, centre, normal, &src.outline, sn);
    if f > 0.0
        && descent.significant(area * f * src.b_max.max_channel())
        && !separated_by(outline, centre, &src.outline, 25.0)
    {
        node_to_node(outline, normal, &src.outline, sn).f
    } else {
        f
    }
}

/// The leaf's mean point form factor to a part of a source, as cheaply as
/// a share needs it: only ratios of two are used, so the centroid rule
/// from four radii away and the degree-2 rule nearer (the graded rule of
/// [`mean_factor`] everywhere made descending rows six times slower for a
/// few tenths of a per cent). A term carrying a significant part of the
/// emitted power (`accurate`) gets the adaptive rule when near: over a wall
/// left as one 10 m² leaf the degree-2 rule favoured a box top's lit half,
/// and the wall gathered 19 % too much from it (soak seed 55). So does a
/// part whose plane cuts through the leaf (a pyramid's face piercing the
/// wall it leans on; not a part sharing an edge with it, which made the
/// gallery's global pass 2.5× slower): there the kernel is singular along the line they meet,
/// and the degree-2 rule gave the wall 77 % too much of that face's light
/// (soak seed 1).
fn share_factor(
    leaf: &ReceiverLeaf<'_>,
    source: &[DVec3],
    source_normal: DVec3,
    accurate: bool,
) -> f64 {
    if separated_by(leaf.outline, leaf.centre, source, 4.0) {
        point_polygon(leaf.centre, leaf.normal, source, source_normal)
    } else if accurate || pierces_plane(leaf.outline, source[0], source_normal) {
        node_to_node(leaf.outline, leaf.normal, source, source_normal).f
    } else {
        polygon_mean(leaf.outline, leaf.normal, |x| {
            point_polygon(x, leaf.normal, source, source_normal)
        })
    }
}

/// The visibility of `link`'s source from the leaf itself, when the link
/// is partial, held by an ancestor, and carries enough light for the
/// difference to matter (f·B_max above the descent thresholds, see
/// [`Descent::exceeds`]), with more rays the more power it carries.
///
/// A link's V is the average over its receiver node; a leaf of that node
/// can see much more or much less (the footprint of a box on a floor sees
/// nothing), and with the ancestor's V the leaf's row sums would not be its
/// own. An estimate `previous` of the same source with as many rays or
/// more is returned as it is: the rays would be the same (same seed) or
/// fewer.
fn leaf_visibility(
    leaf: &ReceiverLeaf<'_>,
    link: &Link,
    f: f64,
    snapshot: &Snapshot,
    descent: Descent<'_>,
    previous: Option<Seen>,
) -> Option<Seen> {
    if link.visibility != Visibility::Partial {
        return None;
    }
    let view = snapshot.view(link.source);
    let irradiance = f * view.b_max.max_channel();
    if !descent.exceeds(irradiance, leaf.area) {
        return None;
    }
    let rays = descent.rays_for(leaf.area * irradiance, LEAF_RAYS, MAX_LEAF_RAYS);
    if let Some(seen) = previous.filter(|s| s.source == link.source && s.rays >= rays) {
        return Some(seen);
    }
    let seed = seed_from(&[
        leaf.node.polygon as u64,
        u64::from(leaf.node.node),
        link.source.polygon as u64,
        u64::from(link.source.node),
        0x1eaf,
    ]);
    let fraction = leaf.seen_fraction(
        descent,
        link.source.polygon,
        &view.outline,
        snapshot.normals[link.source.polygon],
        rays,
        seed,
    );
    Some(Seen {
        source: link.source,
        fraction,
        rays,
    })
}

/// Splits the term of `link` (coefficient `c` on the leaf) over the
/// parts of its source it should gather from (module doc, "Non-uniform
/// sources"), appending (node, share) pairs whose shares add up to 1.
fn descend(
    leaf: &ReceiverLeaf<'_>,
    link: &Link,
    c: f64,
    snapshot: &Snapshot,
    descent: Descent<'_>,
    parts: &mut Vec<(NodeRef, f64)>,
) {
    let sn = snapshot.normals[link.source.polygon];
    // Each node below the link's source carries, besides its share, its own
    // estimate w of the leaf's F·V to it; the final shares are the parts'
    // w normalised once. Normalising level by level multiplied the noise of
    // every level's few rays down the tree: a lamp's hot spot on a wall,
    // many levels down, got 8 % too little of a dark receiver's gather
    // (soak seed 30, against 2 M traced rays).
    let first = parts.len();
    let mut weights_of_parts: Vec<f64> = Vec::new();
    let mut stack = vec![(link.source, 1.0f64, f64::NAN)];
    while let Some((s, share, own)) = stack.pop() {
        let view = snapshot.view(s);
        let spread = (view.b_max - view.b_min).max_channel();
        let children = match view.children {
            Some(ch) if descent.exceeds(c * share * spread, leaf.area) => ch,
            _ => {
                parts.push((s, share));
                weights_of_parts.push(own);
                continue;
            }
        };
        let power = leaf.area * c * share * view.b_max.max_channel();
        let rays = descent.rays_for(power, DESCENT_RAYS, MAX_DESCENT_RAYS);
        let accurate = descent.significant(power);
        let weights = children.map(|child| {
            let cref = NodeRef {
                polygon: s.polygon,
                node: child,
            };
            let outline = &snapshot.view(cref).outline;
            // The leaf's mean factor, not its centre's: a large leaf (a
            // ceiling left whole) sees a source's parts quite differently
            // from its centre (random rooms: +16 % on such a ceiling).
            let mut w = share_factor(leaf, outline, sn, accurate);
            if w > 0.0 && link.visibility == Visibility::Partial {
                let seed = seed_from(&[
                    leaf.node.polygon as u64,
                    u64::from(leaf.node.node),
                    cref.polygon as u64,
                    u64::from(cref.node),
                ]);
                w *= leaf.seen_fraction(descent, cref.polygon, outline, sn, rays, seed);
            }
            (cref, w.max(0.0))
        });
        let total = weights[0].1 + weights[1].1;
        if !(total > 0.0 && total.is_finite()) {
            // Nothing of either child is seen from the leaf (or no ray got
            // through): keep the node's average.
            parts.push((s, share));
            weights_of_parts.push(own);
            continue;
        }
        for &(cref, w) in weights.iter().rev() {
            if w > 0.0 {
                stack.push((cref, share * w / total, w));
            }
        }
    }
    let total: f64 = weights_of_parts.iter().sum();
    if parts.len() - first > 1 && total > 0.0 && total.is_finite() {
        for (p, w) in parts[first..].iter_mut().zip(&weights_of_parts) {
            p.1 = w / total;
        }
    }
    // A fully visible link's V took no rays, so it does not know of the
    // parts of its source a polygon lying face to face on it covers (a ray
    // there is blocked at the contact); its radiosity is that of the
    // exposed part, so the covered part is left out here.
    if link.visibility == Visibility::Full {
        for p in &mut parts[first..] {
            p.1 *= snapshot.view(p.0).exposed;
        }
    }
}

/// Recomputes the coefficients of `rows` from the current visibilities of
/// the links they came from; valid while the tree's nodes and links are
/// otherwise unchanged.
pub(crate) fn refresh_visibility(tree: &Tree, rows: &mut [LeafRow]) {
    for row in rows {
        fill_terms(tree, row);
    }
}

/// One gather sweep of `tree` given every node's radiosity of the previous
/// sweep (`previous[polygon][node]`), then the pull. Returns the largest
/// change of a leaf radiosity (largest channel).
pub(crate) fn sweep_tree(
    tree: &mut Tree,
    rows: &[LeafRow],
    rho: Spectrum,
    emission: Spectrum,
    previous: &[Vec<Spectrum>],
) -> f64 {
    let mut change = 0.0f64;
    for row in rows {
        let mut g = Spectrum::ZERO;
        for &(s, c) in &row.terms {
            g += previous[s.polygon][s.node as usize] * c;
        }
        let b = emission + rho * g;
        let n = &mut tree.nodes[row.leaf as usize];
        change = change.max((b - n.radiosity).abs().max_channel());
        n.radiosity = b;
        n.b_min = b;
        n.b_max = b;
    }
    pull(tree);
    change
}

/// Interior nodes take the area average of their children and the extremes
/// of their leaves, both over the exposed part. Children are appended after their parent, so a reverse
/// scan sees every child before its parent.
fn pull(tree: &mut Tree) {
    for i in (0..tree.nodes.len()).rev() {
        let Some([l, r]) = tree.nodes[i].children else {
            continue;
        };
        let (a, b) = (&tree.nodes[l as usize], &tree.nodes[r as usize]);
        // Over the exposed area: a receiver's F·V to the node sees only
        // that part, so the node's light as a source is its average.
        let (wa, wb) = if a.exposed_area + b.exposed_area > 0.0 {
            (a.exposed_area, b.exposed_area)
        } else {
            (a.area, b.area)
        };
        let w = wa + wb;
        let avg = if w > 0.0 {
            (a.radiosity * wa + b.radiosity * wb) / w
        } else {
            (a.radiosity + b.radiosity) * 0.5
        };
        // The extremes of the exposed leaves, likewise.
        let (lo, hi) = match (a.is_covered(), b.is_covered()) {
            (true, false) => (b.b_min, b.b_max),
            (false, true) => (a.b_min, a.b_max),
            _ => (a.b_min.min(b.b_min), a.b_max.max(b.b_max)),
        };
        let n = &mut tree.nodes[i];
        n.radiosity = avg;
        n.b_min = lo;
        n.b_max = hi;
    }
}
