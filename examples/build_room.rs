//! Using penumbra as a library, without scripts: build the quickstart room
//! in Rust and print its statistics.
//!
//! Run with `cargo run --example build_room`.

use penumbra::geom::DVec3;
use penumbra::scene::{Material, Scene, Spectrum};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let walls = Material::diffuse(Spectrum::splat(0.7));
    let red = Material::diffuse(Spectrum::new(0.6, 0.15, 0.1));
    let lamp = Material::emitter(Spectrum::splat(30.0));

    let mut s = Scene::new();
    s.add_room(
        DVec3::new(-2.0, 0.0, -2.5),
        DVec3::new(2.0, 3.0, 2.5),
        walls,
    )?;
    // u × v = x × z points down, into the room.
    let light = s.add_quad(DVec3::new(-0.5, 2.999, -0.5), DVec3::X, DVec3::Z, lamp)?;
    s.add_box(DVec3::new(-0.5, 0.0, -0.5), DVec3::new(0.5, 1.0, 0.5), red)?;

    let b = s.bounds();
    println!("polygons: {}", s.polygon_count());
    println!("emitters: {:?}", s.emitters());
    println!(
        "bounds:   {:?} .. {:?} (diagonal {} m)",
        b.min,
        b.max,
        s.size()
    );
    println!(
        "light:    polygon {light}, normal {:?}",
        s.polygons[light].normal()
    );
    for d in &s.diagnostics {
        println!("warning:  {d}");
    }
    Ok(())
}
