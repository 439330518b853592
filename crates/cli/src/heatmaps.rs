//! `whitted bench --heatmaps DIR`: where each structure spends its work, on one scale.

use anyhow::{Context, Result};
use rayon::prelude::*;
use std::path::Path;
use whitted_accel::{Accel, AccelKind, TraversalCounters};
use whitted_formats::heatmap::{write_heatmap_png, write_ratio_png};
use whitted_geom::Ray;

/// The work (nodes or cells visited plus primitives tested) of each ray's closest-hit query.
fn costs(accel: &dyn Accel, rays: &[Ray]) -> Vec<f64> {
    rays.par_iter()
        .map(|r| {
            let mut c = TraversalCounters::default();
            let _ = accel.closest_hit_counted(r, &mut c);
            c.total() as f64
        })
        .collect()
}

/// Writes `cost-<accel>.png` (viridis, one scale for all structures: the largest pixel of
/// any of them), `cost-<accel>.exr` (the raw counts) and, for every structure but the BVH,
/// `ratio-<accel>.png` (its cost over the BVH's, log scale from ¼× to 4×), for the primary
/// rays of a `side`² image. Brute force is left out: its cost is the primitive count plus
/// one for every ray. Returns the scale used.
pub fn write(
    dir: &Path,
    built: &[(AccelKind, Box<dyn Accel>)],
    primary: &[Ray],
    side: u32,
    pool: &rayon::ThreadPool,
) -> Result<f64> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let maps: Vec<(AccelKind, Vec<f64>)> = built
        .iter()
        .filter(|(k, _)| *k != AccelKind::Brute)
        .map(|(k, a)| (*k, pool.install(|| costs(a.as_ref(), primary))))
        .collect();
    let scale = maps.iter().flat_map(|(_, c)| c.iter().copied()).fold(1.0, f64::max);
    let bvh = maps.iter().find(|(k, _)| *k == AccelKind::Bvh).map(|(_, c)| c.clone());
    for (kind, cost) in &maps {
        let png = dir.join(format!("cost-{}.png", kind.name()));
        write_heatmap_png(&png, side, side, cost, scale)?;
        let exr = dir.join(format!("cost-{}.exr", kind.name()));
        let window = whitted_render::CropWindow { x0: 0, y0: 0, x1: side, y1: side };
        let aov = whitted_render::AovImage {
            window,
            data: whitted_render::AovData::Cost(cost.iter().map(|&c| c as u64).collect()),
        };
        whitted_formats::heatmap::write_aov(&exr, &aov, None)?;
        let mean = cost.iter().sum::<f64>() / cost.len().max(1) as f64;
        eprintln!(
            "wrote {} (mean {mean:.1}, max {:.0} per ray)",
            png.display(),
            cost.iter().copied().fold(0.0, f64::max)
        );
        if let Some(reference) = &bvh
            && *kind != AccelKind::Bvh
        {
            let ratio = dir.join(format!("ratio-{}.png", kind.name()));
            write_ratio_png(&ratio, side, side, cost, reference)?;
            eprintln!("wrote {}", ratio.display());
        }
    }
    Ok(scale)
}
