//! `whitted trace`: ray queries from a .npy file for other programs.

use crate::args::{TraceArgs, build_params};
use crate::scene_input::{load, pool};
use anyhow::Result;
use rayon::prelude::*;
use std::time::Instant;
use whitted_accel::build;
use whitted_formats::npy;

pub fn run(a: &TraceArgs) -> Result<()> {
    let params = build_params(&a.params)?;
    let rays = npy::read_rays(&a.rays)?;
    let loaded = load(Some(&a.input))?;
    let mut b = loaded.builder;
    if let Some(t) = a.triangle_test {
        b.settings.triangle_test = t;
    }
    let scene = b.build()?;
    let pool = pool(a.threads)?;
    let start = Instant::now();
    let accel = pool.install(|| build(a.accel, scene.primitives().clone(), &params));
    let built = start.elapsed();
    let start = Instant::now();
    let hits = if a.occluded {
        let occ: Vec<u8> = pool.install(|| rays.par_iter().map(|r| u8::from(accel.occluded(r))).collect());
        npy::write_occluded(&a.output, &occ)?;
        occ.iter().filter(|&&o| o == 1).count()
    } else {
        let rows: Vec<[f64; 4]> = pool.install(|| {
            rays.par_iter()
                .map(|r| match accel.closest_hit(r) {
                    Some(h) => [f64::from(h.t), f64::from(h.u), f64::from(h.v), f64::from(h.prim)],
                    None => [f64::INFINITY, 0.0, 0.0, -1.0],
                })
                .collect()
        });
        npy::write_hits(&a.output, &rows)?;
        rows.iter().filter(|r| r[3] >= 0.0).count()
    };
    let traced = start.elapsed();
    if !a.quiet {
        eprintln!(
            "{} rays, {} {} with {} ({} primitives, built in {:.3} s) in {:.3} s on {} threads: {:.2} M rays/s; wrote {}",
            rays.len(),
            hits,
            if a.occluded { "occluded" } else { "hit" },
            a.accel,
            scene.primitives().len(),
            built.as_secs_f64(),
            traced.as_secs_f64(),
            pool.current_num_threads(),
            rays.len() as f64 / traced.as_secs_f64().max(1e-9) * 1e-6,
            a.output.display()
        );
    }
    Ok(())
}
