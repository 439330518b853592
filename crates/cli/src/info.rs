//! `whitted info`.

use crate::args::{InfoArgs, build_params, parse_accel_list};
use crate::scene_input::{load, pool};
use anyhow::Result;
use whitted_accel::{AccelKind, build};
use whitted_render::Light;

pub fn run(a: &InfoArgs) -> Result<()> {
    let kinds: Vec<AccelKind> = parse_accel_list(&a.accel).map_err(anyhow::Error::msg)?;
    let params = build_params(&a.params)?;
    let loaded = load(a.scene.as_deref())?;
    let scene = loaded.builder.build()?;
    let prims = scene.primitives();
    let f = &scene.film;
    println!(
        "image        {}x{}, {} samples per pixel, filter {}",
        f.width, f.height, f.samples_per_pixel, f.filter
    );
    println!(
        "render       max depth {}, accelerator {}, triangle test {}",
        scene.settings.max_depth,
        scene.settings.accel,
        scene.settings.triangle_test.name()
    );
    println!(
        "primitives   {} ({} triangles in {} meshes, {} spheres)",
        prims.len(),
        prims.triangle_count(),
        scene.meshes().len(),
        prims.sphere_count()
    );
    let b = prims.finite_bounds();
    println!("bounds       {} .. {}", b.min, b.max);
    println!("materials    {}", scene.materials().len());
    let area =
        scene.lights().iter().filter(|l| matches!(l, Light::Rect { .. } | Light::Sphere { .. })).count();
    println!("lights       {} ({} area lights)", scene.lights().len(), area);
    let pool = pool(a.threads)?;
    println!();
    println!(
        "{:<8} {:>10} {:>9} {:>8} {:>6} {:>9} {:>9} {:>9} {:>11} {:>7} {:>10} {:>8}",
        "accel",
        "build ms",
        "nodes",
        "leaves",
        "depth",
        "refs",
        "mean/leaf",
        "max/leaf",
        "memory KiB",
        "B/prim",
        "SAH cost",
        "dropped"
    );
    for kind in kinds {
        let accel = pool.install(|| build(kind, prims.clone(), &params));
        let s = accel.stats();
        println!(
            "{:<8} {:>10.3} {:>9} {:>8} {:>6} {:>9} {:>9.2} {:>9} {:>11.1} {:>7.1} {:>10.2} {:>8}",
            kind.name(),
            s.build_time.as_secs_f64() * 1e3,
            s.nodes,
            s.leaves,
            s.depth,
            s.primitive_references,
            s.mean_leaf_primitives(),
            s.max_leaf_primitives,
            s.memory_bytes as f64 / 1024.0,
            s.bytes_per_primitive(),
            s.sah_cost,
            s.dropped_primitives
        );
    }
    Ok(())
}
