//! Composite builders: quads, boxes, prisms, pyramids and rooms, all through
//! [`Scene::add_polygon`]. Each adds all of its faces or, on an error,
//! none: a script that catches the error goes on with the scene it had.

use super::{Material, PolygonId, Scene, SceneError};
use crate::geom::DVec3;

impl Scene {
    /// Runs `build`, and on an error removes the polygons and diagnostics it
    /// added. A prism whose sixth face was degenerate left its first five
    /// in the scene (found by the `script_api` fuzzer).
    fn all_or_nothing<T>(
        &mut self,
        build: impl FnOnce(&mut Scene) -> Result<T, SceneError>,
    ) -> Result<T, SceneError> {
        let (polygons, diagnostics) = (self.polygons.len(), self.diagnostics.len());
        let built = build(self);
        if built.is_err() {
            self.polygons.truncate(polygons);
            self.diagnostics.truncate(diagnostics);
        }
        built
    }

    /// Adds the parallelogram with corners o, o+u, o+u+v, o+v; front = u × v.
    pub fn add_quad(
        &mut self,
        o: DVec3,
        u: DVec3,
        v: DVec3,
        material: Material,
    ) -> Result<PolygonId, SceneError> {
        let ids = self.add_polygon(&[o, o + u, o + u + v, o + v], material)?;
        Ok(ids[0])
    }

    /// Adds an axis-aligned box with outward faces, in the order
    /// −x, +x, −y (bottom), +y (top), −z, +z.
    pub fn add_box(
        &mut self,
        min: DVec3,
        max: DVec3,
        material: Material,
    ) -> Result<Vec<PolygonId>, SceneError> {
        self.add_box_faces(min, max, material, false)
    }

    /// Adds a room: an axis-aligned box whose faces point inward, in the
    /// order floor (−y), ceiling (+y), walls −x, +x, −z, +z.
    pub fn add_room(
        &mut self,
        min: DVec3,
        max: DVec3,
        material: Material,
    ) -> Result<Vec<PolygonId>, SceneError> {
        let ids = self.add_box_faces(min, max, material, true)?;
        // add_box_faces orders −x, +x, −y, +y, −z, +z; rooms list floor first.
        Ok(vec![ids[2], ids[3], ids[0], ids[1], ids[4], ids[5]])
    }

    fn add_box_faces(
        &mut self,
        min: DVec3,
        max: DVec3,
        material: Material,
        inward: bool,
    ) -> Result<Vec<PolygonId>, SceneError> {
        let (lo, hi) = (min.min(max), min.max(max));
        let d = hi - lo;
        let (dx, dy, dz) = (
            DVec3::new(d.x, 0.0, 0.0),
            DVec3::new(0.0, d.y, 0.0),
            DVec3::new(0.0, 0.0, d.z),
        );
        // Each face as (origin, u, v) with u × v outward.
        let faces = [
            (lo, dz, dy),
            (lo + dx, dy, dz),
            (lo, dx, dz),
            (lo + dy, dz, dx),
            (lo, dy, dx),
            (lo + dz, dx, dy),
        ];
        self.all_or_nothing(|s| {
            faces
                .into_iter()
                .map(|(o, u, v)| {
                    if inward {
                        s.add_quad(o, v, u, material)
                    } else {
                        s.add_quad(o, u, v, material)
                    }
                })
                .collect()
        })
    }

    /// Adds a prism: the base polygon (counter-clockwise seen from the side
    /// `height` points to) extruded along `height`. Faces point outward, in
    /// the order base, top, then one side per base edge.
    pub fn add_prism(
        &mut self,
        base: &[DVec3],
        height: DVec3,
        material: Material,
    ) -> Result<Vec<PolygonId>, SceneError> {
        let k = base.len();
        if k < 3 {
            return Err(SceneError::TooFewVertices(k));
        }
        self.all_or_nothing(|s| {
            let mut ids = Vec::with_capacity(k + 2);
            let bottom: Vec<DVec3> = base.iter().rev().copied().collect();
            ids.extend(s.add_polygon(&bottom, material)?);
            let top: Vec<DVec3> = base.iter().map(|&p| p + height).collect();
            ids.extend(s.add_polygon(&top, material)?);
            for i in 0..k {
                let a = base[i];
                let b = base[(i + 1) % k];
                ids.extend(s.add_polygon(&[a, b, b + height, a + height], material)?);
            }
            Ok(ids)
        })
    }

    /// Adds a pyramid: the base polygon (counter-clockwise seen from the
    /// apex side) and one triangle per base edge up to `apex`. Faces point
    /// outward, base first.
    pub fn add_pyramid(
        &mut self,
        base: &[DVec3],
        apex: DVec3,
        material: Material,
    ) -> Result<Vec<PolygonId>, SceneError> {
        let k = base.len();
        if k < 3 {
            return Err(SceneError::TooFewVertices(k));
        }
        self.all_or_nothing(|s| {
            let mut ids = Vec::with_capacity(k + 1);
            let bottom: Vec<DVec3> = base.iter().rev().copied().collect();
            ids.extend(s.add_polygon(&bottom, material)?);
            for i in 0..k {
                ids.extend(s.add_polygon(&[base[i], base[(i + 1) % k], apex], material)?);
            }
            Ok(ids)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Spectrum;

    fn grey() -> Material {
        Material::diffuse(Spectrum::splat(0.5))
    }

    #[test]
    fn box_faces_point_outward() {
        let mut s = Scene::new();
        let c = DVec3::splat(0.5);
        s.add_box(DVec3::ZERO, DVec3::ONE, grey()).unwrap();
        assert_eq!(s.polygon_count(), 6);
        for p in &s.polygons {
            assert!((p.centroid - c).dot(p.normal()) > 0.0);
            assert!((p.area - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn room_faces_point_inward_floor_first() {
        let mut s = Scene::new();
        let ids = s
            .add_room(DVec3::ZERO, DVec3::new(4.0, 3.0, 5.0), grey())
            .unwrap();
        let c = DVec3::new(2.0, 1.5, 2.5);
        for p in &s.polygons {
            assert!((p.centroid - c).dot(p.normal()) < 0.0);
        }
        assert!((s.polygons[ids[0]].normal() - DVec3::Y).length() < 1e-12);
    }

    #[test]
    fn prism_and_pyramid_outward() {
        let mut s = Scene::new();
        let base = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(1.0, 0.0, 0.0),
        ];
        // Counter-clockwise seen from +y: (0,0,0) → (0,0,1) → (1,0,0).
        s.add_prism(&base, DVec3::new(0.0, 2.0, 0.0), grey())
            .unwrap();
        let c = DVec3::new(1.0 / 3.0, 1.0, 1.0 / 3.0);
        for p in &s.polygons {
            assert!((p.centroid - c).dot(p.normal()) > 0.0, "{:?}", p.normal());
        }
        let mut s = Scene::new();
        s.add_pyramid(&base, DVec3::new(0.3, 1.0, 0.3), grey())
            .unwrap();
        let c = DVec3::new(0.3, 0.25, 0.3);
        for p in &s.polygons {
            assert!((p.centroid - c).dot(p.normal()) > 0.0);
        }
    }

    #[test]
    fn rejects_bad_input() {
        let mut s = Scene::new();
        let nan = DVec3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(
            s.add_polygon(&[DVec3::ZERO, DVec3::X, nan], grey()),
            Err(SceneError::NonFinite { .. })
        ));
        let far = DVec3::new(0.0, 2e30, 0.0);
        assert!(matches!(
            s.add_polygon(&[DVec3::ZERO, DVec3::X, far], grey()),
            Err(SceneError::OutOfRange { index: 2, .. })
        ));
        // At the limit itself; the near-origin vertices of a 1e30 polygon
        // would merge as duplicates (1e-12 of its size), so all are far.
        assert!(
            s.add_polygon(&[DVec3::ZERO, DVec3::X * 1e30, far * 0.5], grey())
                .is_ok()
        );
        assert_eq!(
            s.add_polygon(&[DVec3::ZERO, DVec3::X, DVec3::X * 2.0], grey()),
            Err(SceneError::Degenerate)
        );
        let bad = Material::diffuse(Spectrum::splat(1.0));
        assert!(matches!(
            s.add_polygon(&[DVec3::ZERO, DVec3::X, DVec3::Y], bad),
            Err(SceneError::Reflectance { .. })
        ));
    }

    #[test]
    fn a_builder_that_fails_adds_nothing() {
        let mut s = Scene::new();
        s.add_quad(DVec3::ZERO, DVec3::X, DVec3::Z, grey()).unwrap();
        let p = DVec3::new;
        // A non-convex base (split, with a warning) whose last two points
        // coincide: base, top and three sides are fine, the fourth side
        // is a segment.
        let base = [
            p(0.0, 0.0, 0.0),
            p(2.0, 0.0, 0.0),
            p(1.0, 0.0, 0.5),
            p(1.0, 0.0, 2.0),
            p(1.0, 0.0, 2.0),
        ];
        let err = s.add_prism(&base, p(0.0, -1.0, 0.0), grey());
        assert_eq!(err, Err(SceneError::TooFewVertices(2)));
        let apex = p(0.0, 0.0, 1.0);
        // Base and first side, then a side with the apex on its base edge.
        let err = s.add_pyramid(&[p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), apex], apex, grey());
        assert_eq!(err, Err(SceneError::TooFewVertices(2)));
        // The ±x faces, then a flat −y face.
        let err = s.add_box(DVec3::ZERO, p(0.0, 1.0, 1.0), grey());
        assert_eq!(err, Err(SceneError::TooFewVertices(2)));
        assert_eq!(s.polygon_count(), 1);
        assert!(s.diagnostics.is_empty(), "{:?}", s.diagnostics);
    }

    #[test]
    fn non_convex_face_is_split_with_warning() {
        let mut s = Scene::new();
        let l = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(2.0, 1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, 2.0, 0.0),
            DVec3::new(0.0, 2.0, 0.0),
        ];
        let ids = s.add_polygon(&l, grey()).unwrap();
        assert!(ids.len() >= 2);
        let area: f64 = s.polygons.iter().map(|p| p.area).sum();
        assert!((area - 3.0).abs() < 1e-12);
        assert_eq!(s.diagnostics.len(), 1);
    }

    #[test]
    fn non_planar_quad_is_triangulated() {
        let mut s = Scene::new();
        let q = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.2),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let ids = s.add_polygon(&q, grey()).unwrap();
        assert_eq!(ids.len(), 2);
        for p in &s.polygons {
            assert!(p.normal().z > 0.9);
        }
    }
}
