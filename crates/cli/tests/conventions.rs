//! What a new user meets first: inputs refused by name, outputs checked before the work,
//! usage errors with the real ranges, warnings for empty scenes, English counts, a help
//! that lists the values, `--seed`, shell completions, the manual page and bench progress.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{check_rejected, repo, stderr, temp_dir, whitted};
use std::time::Instant;

const FORMATS: &str = ".toml, .pbrt, .gltf, .glb, .obj or .ply";

#[test]
fn unknown_input_extensions_and_empty_files_are_refused() {
    let dir = temp_dir("inputs");
    let ascii_stl = dir.join("tri_ascii.stl");
    std::fs::write(&ascii_stl, "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n").unwrap();
    let binary_stl = dir.join("tri_binary.stl");
    std::fs::write(&binary_stl, [0x80u8, 0xff, 0x00, 0x01].repeat(30)).unwrap();
    let no_ext = dir.join("scene");
    std::fs::write(&no_ext, "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n").unwrap();
    let gltf_gz = dir.join("s.gltf.gz");
    std::fs::write(&gltf_gz, "x").unwrap();
    for (file, found) in [
        (&ascii_stl, "(\".stl\")"),
        (&binary_stl, "(\".stl\")"),
        (&no_ext, "(no extension)"),
        (&gltf_gz, "(\".gltf.gz\")"),
    ] {
        check_rejected(file, &[], &["unknown input format", found, FORMATS]);
    }
    for name in
        ["foo.stl", "empty.toml", "empty.pbrt", "empty.obj", "empty.ply", "empty.gltf", "empty.ply.gz"]
    {
        let file = dir.join(name);
        std::fs::write(&file, "").unwrap();
        let expected: &[&str] = if name == "foo.stl" {
            &["unknown input format"]
        } else {
            &[name, "the file is empty (0 bytes)"]
        };
        check_rejected(&file, &[], expected);
    }
}

#[test]
fn the_output_folder_is_checked_before_the_scene_is_read() {
    let dir = temp_dir("outputs");
    std::fs::create_dir_all(dir.join("folder.png")).unwrap();
    // A scene that takes long to load and render would show the same: the error comes
    // first, about the output, even when the scene itself is missing.
    for (out, expected) in [
        (
            "/nonexistent_dir/x.png",
            "cannot write /nonexistent_dir/x.png: the folder /nonexistent_dir does not exist",
        ),
        ("/proc/x.png", "cannot write /proc/x.png: the folder /proc does not take new files"),
        ("folder.png", "cannot write folder.png: it is a folder"),
    ] {
        let o = whitted(&["render", "no_such_scene.toml", "-o", out], &dir);
        assert_eq!(o.status.code(), Some(1), "{out}: {}", stderr(&o));
        assert!(stderr(&o).starts_with("error: ") && stderr(&o).contains(expected), "{out}: {}", stderr(&o));
    }
    assert!(!std::path::Path::new("/nonexistent_dir").exists(), "nothing is created");
    let start = Instant::now();
    let o = whitted(&["render", "--size", "2000x2000", "--spp", "64", "-o", "/nonexistent_dir/x.png"], &dir);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(start.elapsed().as_secs_f64() < 5.0, "the check comes before a long render");
    let mesh = repo().join("scenes/meshes/teapot.obj");
    let o =
        whitted(&["trace", mesh.to_str().unwrap(), "--rays", "r.npy", "-o", "/nonexistent_dir/h.npy"], &dir);
    assert!(stderr(&o).contains("the folder /nonexistent_dir does not exist"), "{}", stderr(&o));
    let o = whitted(&["bench", mesh.to_str().unwrap(), "--json", "/nonexistent_dir/b.json"], &dir);
    assert!(stderr(&o).contains("the folder /nonexistent_dir does not exist"), "{}", stderr(&o));
}

#[test]
fn out_of_range_flags_are_usage_errors_that_state_the_real_range() {
    let dir = temp_dir("ranges");
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--spp", "0"], "0 is not in 1..=65536"),
        (&["render", "--spp", "100000"], "100000 is not in 1..=65536"),
        (&["render", "--max-depth", "100"], "100 is not in 0..=64"),
        (
            &["render", "--size", "100000x100000"],
            "each side is 1 to 32768 and the image at most 268435456 pixels",
        ),
        (&["render", "--size", "0x10"], "the size must be positive"),
        (&["render", "--tile-size", "0"], "0 is not in 1..=4096"),
        (&["render", "--threads", "0"], "0 is not in 1..=65535"),
        (&["render", "--exposure", "inf"], "expected a finite number of stops"),
        (&["render", "--aov", "cost", "--cost-scale=-3"], "expected a positive finite number, found \"-3\""),
        (
            &["render", "--size", "64x48", "--crop", "0,0,65,10"],
            "crop 0,0,65,10 must be a non-empty rectangle inside the 64x48 image",
        ),
        (
            &["render", "--param", "bvh.bins=100"],
            "--param bvh.bins=100: bvh.bins: cannot use \"100\" (expected 2 to 32)",
        ),
        (&["render", "--param", "bvh.foo=1"], "expected one of bvh.split, bvh.bins"),
        (&["render", "--accel", "octree"], "[possible values: brute, bvh, kdtree, grid]"),
        (&["bench", "--repeat", "0"], "0 is not in 1..=1000"),
        (&["bench", "--primary-size", "9000"], "9000 is not in 1..=8192"),
        (&["bench", "--rays", "primary,diffuse"], "--rays: unknown ray set \"diffuse\""),
        (&["bench", "--accel", "bvh,octree"], "--accel: unknown accelerator \"octree\""),
        (&["info", "--accel", "octree"], "--accel: unknown accelerator \"octree\""),
    ];
    for (args, expected) in cases {
        let mut args = args.to_vec();
        args.extend(["--quiet", "-o", "x.png"].iter().take(if args[0] == "render" { 3 } else { 0 }));
        let o = whitted(&args, &dir);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.starts_with("error: ") && err.contains(expected), "{args:?}: {err}");
        assert!(!err.contains("4294967295"), "{args:?}: {err}");
    }
    assert!(!dir.join("x.png").exists());
}

#[test]
fn a_scene_with_nothing_in_it_renders_with_warnings() {
    let dir = temp_dir("empty-scene");
    // The only shape is one the importer does not support.
    std::fs::write(
        dir.join("curve.pbrt"),
        "LookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" [40]\nWorldBegin\n\
         Shape \"curve\" \"point3 P\" [0 0 0 1 1 1 2 2 2 3 3 3]\n",
    )
    .unwrap();
    std::fs::write(dir.join("camera_only.toml"), "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\n").unwrap();
    std::fs::write(
        dir.join("unlit.toml"),
        "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n",
    )
    .unwrap();
    for (scene, no_prims) in [("curve.pbrt", true), ("camera_only.toml", true), ("unlit.toml", false)] {
        let o = whitted(&["render", scene, "--size", "16x12", "--spp", "1", "-o", "x.png", "--quiet"], &dir);
        let err = stderr(&o);
        assert!(o.status.success(), "{scene}: {err}");
        assert_eq!(err.contains("warning: the scene has no primitives"), no_prims, "{scene}: {err}");
        assert!(err.contains("warning: the scene has no lights"), "{scene}: {err}");
    }
    let o = whitted(&["render", "--size", "16x12", "--spp", "1", "-o", "x.png", "--quiet"], &dir);
    assert!(!stderr(&o).contains("warning"), "the default scene has both: {}", stderr(&o));
}

#[test]
fn counts_are_worded_in_english() {
    let dir = temp_dir("wording");
    let o = whitted(&["render", "--threads", "1", "--spp", "1", "--size", "16x12", "-o", "x.png"], &dir);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains(" at 1 sample per pixel ") && err.contains(" on 1 thread in "), "{err}");
    let mesh = repo().join("scenes/meshes/teapot.obj");
    std::fs::write(
        dir.join("one.toml"),
        format!(
            "[film]\nsamples = 1\n[[objects]]\ntype = \"mesh\"\nfile = \"{}\"\n[[lights]]\ntype = \"point\"\n\
             position = [0, 9, 9]\nintensity = 50\n",
            mesh.display()
        ),
    )
    .unwrap();
    let o = whitted(&["info", "one.toml", "--accel", "bvh"], &dir);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains(", 1 sample per pixel,") && out.contains(" in 1 mesh, 0 spheres)"), "{out}");
    assert!(out.contains("lights       1 (1 point light)") && !out.contains("0 area lights"), "{out}");
    let o = whitted(&["info", "camera_free.toml"], &dir);
    assert_eq!(o.status.code(), Some(1));
    std::fs::write(dir.join("dark.toml"), "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n")
        .unwrap();
    let out =
        String::from_utf8_lossy(&whitted(&["info", "dark.toml", "--accel", "bvh"], &dir).stdout).into_owned();
    assert!(
        out.contains("lights       none") && out.contains("(0 triangles in 0 meshes, 1 sphere)"),
        "{out}"
    );
    let o = whitted(
        &[
            "bench",
            mesh.to_str().unwrap(),
            "--threads",
            "1",
            "--accel",
            "bvh",
            "--rays",
            "primary",
            "--primary-size",
            "8",
            "--repeat",
            "1",
        ],
        &dir,
    );
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("64 rays in 1 set, median of 1 run, 1 thread for the parallel runs"), "{out}");
    assert!(!out.contains("1 threads"), "{out}");
}

#[test]
fn render_help_lists_the_values_and_the_formats_and_the_readme_every_flag() {
    let dir = temp_dir("help");
    let help = String::from_utf8_lossy(&whitted(&["render", "--help"], &dir).stdout).into_owned();
    for expected in [
        "[possible values: brute, bvh, kdtree, grid]",
        "[possible values: watertight, moller-trumbore]",
        "(.toml, .pbrt, .gltf, .glb)",
        "(.obj, .ply)",
        "1 to 65536",
        "0 to 64",
    ] {
        assert!(help.contains(expected), "render --help should contain {expected:?}:\n{help}");
    }
    // Every option of `render` is in the README's table.
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let flags: Vec<&str> = help
        .lines()
        .filter_map(|l| l.trim_start().split([' ', ',', '=']).find(|w| w.starts_with("--")))
        .filter(|f| !matches!(*f, "--help" | "--version"))
        .collect();
    assert!(flags.len() >= 15, "{flags:?}");
    for flag in flags {
        assert!(
            readme.contains(&format!("| `{flag}")) || readme.contains(&format!("`, `{flag}")),
            "README's table lacks {flag}"
        );
    }
    assert!(readme.contains("| `-q`, `--quiet`"), "README's table lacks -q");
}

#[test]
fn seed_changes_the_noise_and_the_scene_seed_is_the_default() {
    let dir = temp_dir("seed");
    let scene = repo().join("scenes/cornell.toml");
    let run = |extra: &[&str], out: &str| {
        let mut args =
            vec!["render", scene.to_str().unwrap(), "--size", "24x18", "--spp", "2", "--quiet", "-o", out];
        args.extend_from_slice(extra);
        let o = whitted(&args, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        whitted_formats::image_io::read_pfm(&dir.join(out)).unwrap().2
    };
    let default = run(&[], "default.pfm");
    assert!(default == run(&["--seed", "0"], "seed0.pfm"), "cornell.toml's seed is 0, the default");
    let other = run(&["--seed", "7"], "seed7.pfm");
    assert!(default != other, "another seed draws other samples");
    assert!(other == run(&["--seed", "7", "--threads", "1"], "seed7b.pfm"), "and is deterministic");
}

#[test]
fn completions_and_the_manual_page() {
    let dir = temp_dir("completions");
    for (shell, marker) in [
        ("bash", "_whitted()"),
        ("zsh", "#compdef whitted"),
        ("fish", "complete -c whitted"),
        ("powershell", "Register-ArgumentCompleter"),
    ] {
        let o = whitted(&["completions", shell], &dir);
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        assert!(out.contains(marker), "{shell}: {marker} missing");
        for word in ["render", "trace", "aov", "spp", "kdtree"] {
            assert!(out.contains(word), "{shell}: {word} missing");
        }
    }
    assert_eq!(whitted(&["completions", "tcsh"], &dir).status.code(), Some(2));
    let o = whitted(&["man"], &dir);
    let page = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(page.starts_with(".ie") || page.contains(".TH whitted"), "{}", &page[..200.min(page.len())]);
    for word in ["render", "bench", "trace", "completions", "Whitted"] {
        assert!(page.contains(word), "man: {word} missing");
    }
}

#[test]
fn bench_prints_each_structure_as_it_goes_and_no_bar_into_a_pipe() {
    let dir = temp_dir("bench-progress");
    let mesh = repo().join("scenes/meshes/teapot.obj");
    let o = whitted(
        &[
            "bench",
            mesh.to_str().unwrap(),
            "--accel",
            "bvh,grid",
            "--rays",
            "primary,shadow",
            "--primary-size",
            "16",
            "--repeat",
            "2",
            "--single-only",
        ],
        &dir,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let rows: Vec<&str> = out
        .lines()
        .filter(|l| l.starts_with("bvh ") || l.starts_with("grid "))
        .filter(|l| l.contains("closest") || l.contains(" any "))
        .collect();
    assert_eq!(rows.len(), 8, "{out}");
    assert!(
        rows[..4].iter().all(|r| r.starts_with("bvh")) && rows[4..].iter().all(|r| r.starts_with("grid")),
        "{out}"
    );
    let err = stderr(&o);
    assert!(
        !err.contains('\r') && !err.contains('\u{1b}'),
        "no progress bar when stderr is not a terminal: {err:?}"
    );
}
