//! Initial linking (paper §4): for every pair of input polygons that face
//! each other, a link each way between their roots, classified fully or
//! partially visible by shaft culling and rays. Fully occluded pairs are
//! dropped, except those involving a primary source, which are kept apart
//! ([`InitialLinks::occluded_primary`]) because the local pass recomputes
//! visibility to primary sources exactly; a primary pair that could carry
//! at least 0.2 % of the emitted power is first tested again with many
//! more rays, since rays that all miss a narrow gap would leave what it
//! lets through out of the global pass. Optional culling (paper §7): links
//! that involve no primary source and whose form factor is below a threshold
//! are dropped.

use crate::control::Control;
use crate::formfactor::{MAX_VISIBILITY_RAYS, Visibility, node_to_node_pair};
use crate::geom::DVec3;
use crate::global::{
    GlobalError, Link, LinkEnd, NodeRef, RETEST_RAYS, SIGNIFICANT_POWER, estimate_visibility,
    ray_boost,
};
use crate::scene::{PolygonId, Scene};
use crate::trace::Tracer;
use rayon::prelude::*;
use std::time::Instant;

/// Options of the initial linking stage.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkingOptions {
    /// The primary sources; `None` means the scene's emitters.
    pub primary_sources: Option<Vec<PolygonId>>,
    /// Links involving no primary source with a form factor F_rs below this
    /// are dropped (0 keeps everything).
    pub cull_threshold: f64,
    /// Rays per visibility estimate when the shaft is not empty.
    pub visibility_rays: u32,
    /// Most links (two per facing pair, kept, culled or occluded) the stage
    /// may make: counted as they are made, so the n² pairs of a large
    /// scene stop with [`GlobalError::Budget`] instead of filling memory.
    /// [`crate::global::global_pass`] passes its own `max_links`.
    pub max_links: usize,
}

impl Default for LinkingOptions {
    fn default() -> Self {
        LinkingOptions {
            primary_sources: None,
            cull_threshold: 0.0,
            visibility_rays: 16,
            max_links: 8_000_000,
        }
    }
}

/// Counters of the initial linking stage (paper Tables 1 and 3).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkingStats {
    /// Input polygons.
    pub input_polygons: usize,
    /// Directed links between facing polygons, before culling and before
    /// dropping occluded ones (the paper's "initial links").
    pub initial_links: usize,
    /// Active links kept (the paper's "links after culling").
    pub links_after_culling: usize,
    /// Links dropped by the form-factor threshold (their visibility is not
    /// computed).
    pub culled: usize,
    /// Links found fully occluded (including the primary ones kept apart).
    pub occluded: usize,
    /// Active links classified fully visible.
    pub fully_visible: usize,
    /// Active links classified partially visible.
    pub partially_visible: usize,
    /// Wall-clock seconds.
    pub seconds: f64,
}

/// The result of initial linking.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct InitialLinks {
    /// Active links per receiver polygon (indexed by receiver id), sorted by
    /// source id; every link joins two root nodes.
    pub per_receiver: Vec<Vec<Link>>,
    /// Fully occluded links with a primary source at one end (both
    /// directions), sorted by (receiver, source).
    pub occluded_primary: Vec<Link>,
    /// The primary sources used (sorted).
    pub primary_sources: Vec<PolygonId>,
    /// Counters.
    pub stats: LinkingStats,
}

impl InitialLinks {
    /// Total number of active links.
    pub fn count(&self) -> usize {
        self.per_receiver.iter().map(Vec::len).sum()
    }
}

/// Per unordered pair: the two directed links, or why they were dropped.
enum PairLinks {
    Active(Link),
    Culled,
    /// Kept (for the local pass) when a primary source is involved.
    Occluded(Option<Link>),
}

/// Links every facing pair of polygons (see the module documentation).
/// Parallel over receivers; the output is the same for any thread count.
pub fn initial_links(
    scene: &Scene,
    tracer: &Tracer,
    options: &LinkingOptions,
    control: &Control,
) -> Result<InitialLinks, GlobalError> {
    let start = Instant::now();
    if !(1..=MAX_VISIBILITY_RAYS).contains(&options.visibility_rays) {
        return Err(GlobalError::InvalidOption {
            name: "visibility_rays",
            message: format!(
                "expected 1 to {MAX_VISIBILITY_RAYS} rays, got {}",
                options.visibility_rays
            ),
        });
    }
    if !(options.cull_threshold >= 0.0 && options.cull_threshold.is_finite()) {
        return Err(GlobalError::InvalidOption {
            name: "cull_threshold",
            message: format!(
                "expected a finite value ≥ 0, got {}",
                options.cull_threshold
            ),
        });
    }
    let n = scene.polygons.len();
    let primary = resolve_primary(scene, options.primary_sources.as_deref())?;
    let mut is_primary = vec![false; n];
    for &p in &primary {
        is_primary[p] = true;
    }
    let eps = 1e-9 * scene.size();
    let emitted = scene.emitted_power().max(f64::MIN_POSITIVE);
    let done = std::sync::atomic::AtomicU64::new(0);
    // Every facing pair is two links in the stats, whatever becomes of
    // them; each task charges its pairs in batches of 64.
    let made = std::sync::atomic::AtomicUsize::new(0);
    let charge = |pairs: usize| -> Result<(), GlobalError> {
        let links = 2 * pairs;
        if made.fetch_add(links, std::sync::atomic::Ordering::Relaxed) + links > options.max_links {
            return Err(GlobalError::Budget {
                what: "links",
                limit: options.max_links,
            });
        }
        Ok(())
    };
    control.progress("initial linking", 0, Some(n as u64));
    // Each unordered pair (r, s), r < s, is handled by r's task: visibility
    // is symmetric, so it is sampled once and shared by both directions.
    let per_lower: Vec<Vec<(PolygonId, [PairLinks; 2])>> = (0..n)
        .into_par_iter()
        .map(|r| -> Result<_, GlobalError> {
            control.check()?;
            let pr = &scene.polygons[r];
            let mut out = Vec::new();
            let mut facing = 0usize;
            for s in (r + 1)..n {
                let ps = &scene.polygons[s];
                if !faces(pr.frame.origin, pr.frame.n, &ps.vertices, eps)
                    || !faces(ps.frame.origin, ps.frame.n, &pr.vertices, eps)
                {
                    continue;
                }
                facing += 1;
                if facing.is_multiple_of(64) {
                    control.check()?;
                    charge(64)?;
                }
                let prim = is_primary[r] || is_primary[s];
                let cull = |f: f64| !prim && f < options.cull_threshold;
                let (rr, sr) = (NodeRef::root(r), NodeRef::root(s));
                let ends = (
                    LinkEnd {
                        node: rr,
                        outline: &pr.vertices,
                        normal: pr.frame.n,
                    },
                    LinkEnd {
                        node: sr,
                        outline: &ps.vertices,
                        normal: ps.frame.n,
                    },
                );
                let pair = || node_to_node_pair(&pr.vertices, pr.frame.n, &ps.vertices, ps.frame.n);
                let visibility =
                    || estimate_visibility(scene, tracer, ends.0, ends.1, options.visibility_rays);
                // Without a threshold nothing is culled, and the pairs
                // found occluded (40 % in furnished rooms) need no form
                // factor unless a primary source keeps them: rays first.
                let (v, factors) = if options.cull_threshold > 0.0 && !prim {
                    let (f_rs, f_sr) = pair();
                    if cull(f_rs.f) && cull(f_sr.f) {
                        out.push((s, [PairLinks::Culled, PairLinks::Culled]));
                        continue;
                    }
                    (visibility(), Some((f_rs, f_sr)))
                } else {
                    (visibility(), None)
                };
                if v.class == Visibility::Occluded && !prim {
                    out.push((s, [PairLinks::Occluded(None), PairLinks::Occluded(None)]));
                    continue;
                }
                let (f_rs, f_sr) = factors.unwrap_or_else(pair);
                // A primary pair whose rays all found V = 0 may still see
                // through a gap; kept apart, or linked with V = 0, it would
                // carry nothing in the first solve, so one that could carry
                // a significant share of the power is tested again with many
                // more rays. V = 0 includes partial pairs whose open rays all
                // had zero weight (their receiver points lay behind the
                // source's plane): one such link of 15 in a box-and-prism
                // scene set the tolerance scale (ToleranceScale) 7,500 times
                // too low, and its global pass took 10 s instead of 0.3 s.
                let share = (pr.area * f_rs.f * ps.material.emission.max_channel())
                    .max(ps.area * f_sr.f * pr.material.emission.max_channel())
                    / emitted;
                let v = if v.v <= 0.0 && share >= SIGNIFICANT_POWER {
                    let rays = f64::from(RETEST_RAYS) * ray_boost(share);
                    let again = estimate_visibility(scene, tracer, ends.0, ends.1, rays as u32);
                    // Rays did pass: not occluded, whatever the second test.
                    if again.class == Visibility::Occluded && v.class == Visibility::Partial {
                        v
                    } else {
                        again
                    }
                } else {
                    v
                };
                if f_rs.f_max <= 0.0 && f_sr.f_max <= 0.0 {
                    continue;
                }
                let make = |culled: bool, l: Link| {
                    if v.class == Visibility::Occluded {
                        PairLinks::Occluded(Some(l))
                    } else if culled {
                        PairLinks::Culled
                    } else {
                        PairLinks::Active(l)
                    }
                };
                let links = [
                    make(cull(f_rs.f), Link::from_estimates(rr, sr, f_rs, v)),
                    make(cull(f_sr.f), Link::from_estimates(sr, rr, f_sr, v)),
                ];
                out.push((s, links));
            }
            charge(facing % 64)?;
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            control.progress("initial linking", d, Some(n as u64));
            Ok(out)
        })
        .collect::<Result<_, _>>()?;

    let mut stats = LinkingStats {
        input_polygons: n,
        ..Default::default()
    };
    let mut per_receiver: Vec<Vec<Link>> = vec![Vec::new(); n];
    let mut occluded_primary = Vec::new();
    for (r, pairs) in per_lower.into_iter().enumerate() {
        for (s, links) in pairs {
            for (k, pl) in links.into_iter().enumerate() {
                stats.initial_links += 1;
                let receiver = if k == 0 { r } else { s };
                match pl {
                    PairLinks::Active(l) => {
                        match l.visibility {
                            Visibility::Full => stats.fully_visible += 1,
                            _ => stats.partially_visible += 1,
                        }
                        per_receiver[receiver].push(l);
                    }
                    PairLinks::Culled => stats.culled += 1,
                    PairLinks::Occluded(kept) => {
                        stats.occluded += 1;
                        occluded_primary.extend(kept);
                    }
                }
            }
        }
    }
    for list in &mut per_receiver {
        list.sort_by_key(|l| l.source);
    }
    occluded_primary.sort_by_key(|l| (l.receiver, l.source));
    stats.links_after_culling = per_receiver.iter().map(Vec::len).sum();
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(InitialLinks {
        per_receiver,
        occluded_primary,
        primary_sources: primary,
        stats,
    })
}

/// The primary sources: the given ids (checked, sorted, deduplicated) or
/// the scene's emitters.
pub fn resolve_primary(
    scene: &Scene,
    given: Option<&[PolygonId]>,
) -> Result<Vec<PolygonId>, GlobalError> {
    let n = scene.polygons.len();
    let mut v = match given {
        Some(ids) => {
            if let Some(&bad) = ids.iter().find(|&&i| i >= n) {
                return Err(GlobalError::InvalidOption {
                    name: "primary_sources",
                    message: format!("polygon id {bad} does not exist (the scene has {n})"),
                });
            }
            ids.to_vec()
        }
        None => scene.emitters(),
    };
    v.sort_unstable();
    v.dedup();
    Ok(v)
}

/// True when some vertex of `other` lies strictly in front of the plane
/// (`origin`, `normal`).
fn faces(origin: DVec3, normal: DVec3, other: &[DVec3], eps: f64) -> bool {
    other.iter().any(|&p| (p - origin).dot(normal) > eps)
}
