//! `whitted bench`: every structure on the same deterministic rays, side by side.
//!
//! `mod.rs` sets up (the rays), measures and reports; `report.rs` holds the results and
//! their table rows, `plot.rs` the SVG chart of them.

mod plot;
mod report;

use crate::args::{BenchArgs, build_params};
use crate::raysets::{self, RaySet};
use crate::scene_input::{load, pool};
use crate::text::{count, count_usize};
use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use report::{AccelResult, QueryResult, Rate, Report, SetResult};
use std::hint::black_box;
use std::io::{IsTerminal, Write};
use std::time::Instant;
use whitted_accel::{Accel, AccelKind};
use whitted_formats::npy;
use whitted_geom::Ray;
use whitted_render::Scene;

/// The shortest a timed measurement lasts: a set that one pass traces faster is traced
/// that many times over in one measurement (in one task of the pool). On two threads a
/// short pass pays a share for the pool's threads starting: the bunny's 227,511 shadow
/// rays, 13 ms a pass, measured 1.55–1.68× the one-thread rate, and the same rays four
/// times over in one pass 1.92–2.00× (2026-12-22).
const MIN_TIMED_SECS: f64 = 0.1;

/// Runs the query over `rays` `passes` times, on this thread or on `pool`, returning the
/// seconds of one pass (the mean) and the number of hits of one pass. The rays go in
/// chunks of 1024 to the batch queries, as `whitted trace` and the Python package hand
/// them over.
fn run(
    accel: &dyn Accel,
    rays: &[Ray],
    any: bool,
    pool: Option<&rayon::ThreadPool>,
    passes: u32,
) -> (f64, u64) {
    const CHUNK: usize = 1024;
    let count = |chunk: &[Ray]| -> u64 {
        if any {
            let mut out = [false; CHUNK];
            let out = &mut out[..chunk.len()];
            accel.occluded_many(black_box(chunk), out);
            out.iter().map(|&o| u64::from(o)).sum()
        } else {
            let mut out = [None; CHUNK];
            let out = &mut out[..chunk.len()];
            accel.closest_hits(black_box(chunk), out);
            out.iter().map(|o| u64::from(o.is_some())).sum()
        }
    };
    let passes = passes.max(1);
    let pass = || -> u64 {
        match pool {
            None => rays.chunks(CHUNK).map(count).sum(),
            Some(_) => rays.par_chunks(CHUNK).map(count).sum(),
        }
    };
    let start = Instant::now();
    let hits = match pool {
        None => (0..passes).fold(0, |_, _| pass()),
        Some(p) => p.install(|| (0..passes).fold(0, |_, _| pass())),
    };
    (start.elapsed().as_secs_f64() / f64::from(passes), black_box(hits))
}

/// How many passes make a measurement of at least [`MIN_TIMED_SECS`], from one pass's
/// seconds.
fn passes_for(secs: f64) -> u32 {
    if secs > 0.0 { (MIN_TIMED_SECS / secs).ceil().clamp(1.0, 10_000.0) as u32 } else { 1 }
}

/// A progress bar over the runs of one structure on one ray set, on stderr; hidden when
/// stderr is not a terminal.
fn progress_bar(kind: AccelKind, set: &RaySet, runs: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let style =
        ProgressStyle::with_template("{spinner} {msg:<28} [{bar:30}] {pos}/{len} runs, {elapsed} elapsed")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(runs).with_style(style).with_message(format!("{kind} on {} rays", set.name))
}

/// The runs [`measure`] makes of one query: an untimed one and `repeat` timed ones per
/// thread setting, then one counted.
fn runs_per_query(repeat: u32, single: bool, threads: bool) -> u64 {
    (u64::from(single) + u64::from(threads)) * (u64::from(repeat) + 1) + 1
}

fn measure(
    accel: &dyn Accel,
    set: &RaySet,
    any: bool,
    repeat: u32,
    single: bool,
    pool: Option<&rayon::ThreadPool>,
    bar: &ProgressBar,
) -> QueryResult {
    let rays = &set.rays;
    let mrays = |secs: f64| if secs > 0.0 { rays.len() as f64 / secs * 1e-6 } else { 0.0 };
    let mut hits = 0;
    let mut rate = |p: Option<&rayon::ThreadPool>| {
        // One untimed pass warms the caches and the page tables, and tells how many
        // passes each measurement takes.
        let (secs, h) = run(accel, rays, any, p, 1);
        hits = h;
        let passes = passes_for(secs);
        bar.inc(1);
        Rate::of(
            (0..repeat)
                .map(|_| {
                    let r = mrays(run(accel, rays, any, p, passes).0);
                    bar.inc(1);
                    r
                })
                .collect(),
        )
    };
    let single_thread = single.then(|| rate(None));
    let all_threads = pool.map(|p| rate(Some(p)));
    let mut c = whitted_accel::TraversalCounters::default();
    for r in rays {
        if any {
            accel.occluded_counted(r, &mut c);
        } else {
            accel.closest_hit_counted(r, &mut c);
        }
    }
    bar.inc(1);
    let per_ray = |x: u64| x as f64 / rays.len().max(1) as f64;
    QueryResult {
        hits,
        nodes_per_ray: per_ray(c.nodes),
        primitives_per_ray: per_ray(c.primitives),
        single_thread,
        all_threads,
    }
}

pub fn run_bench(a: &BenchArgs) -> Result<()> {
    let params = build_params(&a.params)?;
    for out in a.json.iter().chain(&a.plot) {
        crate::output::check_writable(out)?;
    }
    let loaded = load(a.input.as_deref())?;
    let kinds: &[AccelKind] = if a.export_rays.is_none() { &a.accel } else { &[] };
    let scene = crate::scene_input::build_scene(loaded.builder, a.flatten_instances, kinds)?;
    let all = pool(a.threads)?;
    let threads = all.current_num_threads();
    let sets: Vec<RaySet> = match &a.rays_dir {
        Some(dir) => a
            .rays
            .iter()
            .map(|&name| Ok(RaySet { name, rays: npy::read_rays(&dir.join(format!("{name}.npy")))? }))
            .collect::<Result<_>>()?,
        None => all.install(|| raysets::make(&scene, &a.rays, a.primary_size, a.incoherent as usize)),
    };
    if let Some(dir) = &a.export_rays {
        return export(dir, &scene, &sets);
    }
    if sets.iter().all(|s| s.rays.is_empty()) {
        bail!("no rays to trace");
    }

    let input = a
        .input
        .as_ref()
        .map_or_else(|| crate::scene_input::DEFAULT_SCENE_NAME.to_owned(), |p| p.display().to_string());
    println!(
        "{input}: {}, {} in {}, median of {}, {} for the parallel runs",
        crate::scene_input::describe_primitives(&scene),
        count_usize(sets.iter().map(|s| s.rays.len()).sum::<usize>(), "ray", "rays"),
        count_usize(sets.len(), "set", "sets"),
        count(a.repeat, "run", "runs"),
        count_usize(threads, "thread", "threads")
    );
    println!();
    report::print_build_header();
    let mut built: Vec<(AccelKind, Box<dyn Accel>)> = Vec::with_capacity(a.accel.len());
    for &kind in &a.accel {
        let accel = all.install(|| scene.build_accel(kind, &params));
        report::print_build_row(kind.name(), accel.stats());
        built.push((kind, accel));
    }
    println!();
    report::print_query_header(&count_usize(threads, "thread", "threads"));
    let mut results = Vec::new();
    for (kind, accel) in &built {
        let set_results = measure_structure(a, *kind, accel.as_ref(), &scene, &sets, &all);
        // The structure's rows are out as soon as it is measured, even through a pipe.
        std::io::stdout().flush()?;
        results.push(AccelResult::new(kind.name(), accel.stats(), set_results));
    }
    check_agreement(&sets, &results)?;
    let report = Report {
        schema: 1,
        input,
        primitives: scene.primitives().len(),
        threads,
        repeat: a.repeat,
        triangle_test: scene.settings().triangle_test.name(),
        results,
    };
    write_outputs(a, &report, &scene, &sets, &built, &all)
}

/// Writes the ray sets and the triangles (in primitive-id order, so that peers trace the
/// very same geometry) into `dir`.
fn export(dir: &std::path::Path, scene: &Scene, sets: &[RaySet]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for s in sets {
        let path = dir.join(format!("{}.npy", s.name));
        npy::write_rays(&path, &s.rays)?;
        eprintln!("wrote {} ({} rays)", path.display(), s.rays.len());
    }
    let prims = scene.primitives();
    let tris: Vec<_> = (0..prims.triangle_count() as u32).map(|i| prims.triangle(i)).collect();
    let path = dir.join("triangles.npy");
    npy::write_triangles(&path, &tris)?;
    eprintln!(
        "wrote {} ({} triangles; {} spheres not exported)",
        path.display(),
        tris.len(),
        prims.sphere_count()
    );
    Ok(())
}

/// Measures both queries of structure `kind` on every ray set, printing their rows.
fn measure_structure(
    a: &BenchArgs,
    kind: AccelKind,
    accel: &dyn Accel,
    scene: &Scene,
    sets: &[RaySet],
    all: &rayon::ThreadPool,
) -> Vec<SetResult> {
    let mut set_results = Vec::new();
    for full in sets {
        // Brute force runs on an evenly spread subset, at most about 2·10⁸ primitive
        // tests per run, so the baseline takes seconds and not hours.
        let subset;
        let set = if kind == AccelKind::Brute {
            let stride = (full.rays.len() * scene.primitives().len().max(1)).div_ceil(200_000_000).max(1);
            subset = RaySet { name: full.name, rays: full.rays.iter().step_by(stride).copied().collect() };
            &subset
        } else {
            full
        };
        let pool = (!a.single_only).then_some(all);
        let single = !a.threads_only;
        let bar = progress_bar(kind, set, 2 * runs_per_query(a.repeat, single, pool.is_some()));
        let closest = measure(accel, set, false, a.repeat, single, pool, &bar);
        let any = measure(accel, set, true, a.repeat, single, pool, &bar);
        bar.finish_and_clear();
        for (q, r) in [("closest", &closest), ("any", &any)] {
            report::print_query_row(kind.name(), set.name, set.rays.len(), q, r);
        }
        set_results.push(SetResult { rays: set.name, count: set.rays.len(), closest, any });
    }
    set_results
}

/// Every structure must find the same hits on the same rays.
fn check_agreement(sets: &[RaySet], results: &[AccelResult]) -> Result<()> {
    for (i, set) in sets.iter().enumerate() {
        let counts: Vec<(u64, u64)> = results
            .iter()
            .filter(|r| r.sets[i].count == set.rays.len())
            .map(|r| (r.sets[i].closest.hits, r.sets[i].any.hits))
            .collect();
        if counts.windows(2).any(|w| w[0] != w[1]) {
            bail!("the structures disagree on the {} rays: hits {counts:?}", set.name);
        }
    }
    Ok(())
}

/// The JSON report, the heatmaps and the plot that were asked for.
fn write_outputs(
    a: &BenchArgs,
    report: &Report,
    scene: &Scene,
    sets: &[RaySet],
    built: &[(AccelKind, Box<dyn Accel>)],
    all: &rayon::ThreadPool,
) -> Result<()> {
    if let Some(path) = &a.json {
        let text = serde_json::to_string_pretty(report)?;
        std::fs::write(path, text + "\n").with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &a.heatmaps {
        let primary = match sets.iter().find(|s| s.name == "primary") {
            Some(s) if a.rays_dir.is_none() => s.rays.clone(),
            _ => raysets::primary(scene, a.primary_size),
        };
        let scale = crate::heatmaps::write(dir, built, &primary, a.primary_size, all)?;
        eprintln!("heatmaps on one scale: 0 to {scale} nodes + primitives per ray");
    }
    if let Some(path) = &a.plot {
        plot::bar_chart(path, report)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
