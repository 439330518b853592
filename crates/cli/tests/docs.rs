//! The documentation stays true: every TOML snippet in docs/ parses as a scene, the
//! complete example of docs/scene-format.md renders with the default accelerator, and
//! every build setting is in docs/accel.md with its default.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{repo, stderr, temp_dir, whitted};
use std::path::Path;

/// The ```toml blocks of a Markdown file, with the line each starts on.
fn toml_blocks(text: &str) -> Vec<(usize, String)> {
    let mut blocks = Vec::new();
    let mut current: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        match (&mut current, line.trim_start()) {
            (None, l) if l.starts_with("```toml") => current = Some((i + 1, String::new())),
            (Some(_), l) if l.starts_with("```") => blocks.extend(current.take()),
            (Some((_, body)), _) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, _) => {}
        }
    }
    blocks
}

#[test]
fn every_toml_snippet_in_docs_parses_as_a_scene() {
    let (mut count, mut missing_files) = (0, 0);
    for entry in std::fs::read_dir(repo().join("docs")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "md") {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        for (line, block) in toml_blocks(&text) {
            // Snippets name files next to the scene (meshes, textures) as a user's would:
            // read them from the repository's scenes/ folder, where the shipped ones are.
            let scene = repo().join("scenes").join(format!("snippet-{line}.toml"));
            let name = format!("{}:{line}", path.display());
            // A snippet of keys without a table (a transform, say) belongs in an object.
            let first = block.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#'));
            let block = match first {
                Some(l) if !l.starts_with('[') => {
                    format!("[[objects]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\n{block}")
                }
                _ => block,
            };
            let mut block = block;
            loop {
                match whitted_formats::parse_scene(&block, &scene) {
                    Ok(loaded) => {
                        loaded.builder.build().unwrap_or_else(|e| panic!("{name}: {e}\n{block}"));
                        break;
                    }
                    // A snippet may name a file of the user's, or a material defined in
                    // another snippet (given here as the default material); anything else
                    // is a stale snippet.
                    Err(e) if e.to_string().contains("file not found") => {
                        missing_files += 1;
                        break;
                    }
                    Err(e) => match e.to_string().split("no material named \"").nth(1) {
                        Some(rest)
                            if !block
                                .contains(&format!("[materials.{}]", rest.split('"').next().unwrap())) =>
                        {
                            let material = rest.split('"').next().unwrap().to_owned();
                            block = format!("[materials.{material}]\n{block}");
                        }
                        _ => panic!("{name}: {e}\n{block}"),
                    },
                }
            }
            count += 1;
        }
    }
    assert!(count >= 15, "only {count} snippets found");
    assert!(
        missing_files * 3 <= count,
        "{missing_files} of {count} snippets name files that are not shipped"
    );
}

#[test]
fn the_complete_example_of_the_scene_format_renders_with_the_bvh() {
    let text = std::fs::read_to_string(repo().join("docs/scene-format.md")).unwrap();
    let start = text.find("## A complete example").unwrap();
    let (_, example) = toml_blocks(&text[start..]).into_iter().next().unwrap();
    assert!(example.contains("accelerator = \"bvh\""), "the example shows the default accelerator");
    let dir = temp_dir("complete-example");
    std::fs::write(dir.join("example.toml"), &example).unwrap();
    let o = whitted(&["info", "example.toml", "--accel", "bvh"], &dir);
    assert!(String::from_utf8_lossy(&o.stdout).contains("accelerator bvh"), "{}", stderr(&o));
    let o = whitted(&["render", "example.toml", "--size", "80x60", "--spp", "1", "-o", "example.png"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains(" with bvh ") && !stderr(&o).contains("warning"), "{}", stderr(&o));
    let img = image::open(dir.join("example.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (80, 60));
    let sky = img.get_pixel(40, 1).0;
    assert!(sky[2] > sky[0] && sky[2] > 120, "a blue sky at the top, found {sky:?}");
    // The accelerator table row names every structure and the default.
    let row = text.lines().find(|l| l.starts_with("| `accelerator`")).unwrap();
    assert!(
        row.contains("`\"bvh\"`") && ["kdtree", "grid", "brute"].iter().all(|k| row.contains(k)),
        "{row}"
    );
}

#[test]
fn every_build_setting_is_documented_with_its_default() {
    let accel_md = std::fs::read_to_string(repo().join("docs/accel.md")).unwrap();
    let defaults = whitted_accel::BuildParams::default();
    for p in whitted_accel::PARAMS {
        let row = format!("| `{}` | {} | `{}` |", p.name, p.values, defaults.get(p.name).unwrap());
        assert!(accel_md.contains(&row), "docs/accel.md lacks the row {row}");
    }
    let o = whitted(&["info", "--params"], Path::new("."));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(out.lines().count(), whitted_accel::PARAMS.len() + 1, "{out}");
    let leaf = out.lines().find(|l| l.starts_with("bvh.leaf_size ")).unwrap();
    assert!(leaf.contains("1 to 1048576") && leaf.split_whitespace().any(|w| w == "4"), "{leaf}");
}

#[test]
fn the_stale_claims_are_gone() {
    let pbrt = std::fs::read_to_string(repo().join("scenes/pbrt/README.md")).unwrap();
    let veach = std::fs::read_to_string(repo().join("scenes/pbrt/veach-mis/scene-v4.pbrt")).unwrap();
    let lights = veach.matches("AreaLightSource").count();
    let words = ["no", "one", "two", "three", "four", "five"];
    assert!(pbrt.contains(&format!("{} spherical area lights", words[lights])), "veach-mis has {lights}");
    let cargo = std::fs::read_to_string(repo().join("crates/formats/Cargo.toml")).unwrap();
    let lib = std::fs::read_to_string(repo().join("crates/formats/src/lib.rs")).unwrap();
    for what in ["pbrt", "glTF", ".npy", "heatmaps"] {
        assert!(cargo.contains(what), "the formats crate's description lacks {what}");
        assert!(lib.contains(what), "the formats crate's docs lack {what}");
    }
}
