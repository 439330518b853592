//! `whitted audit`: the shipped meshes, a mesh with a hole, JSON output, usage errors.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{repo, stderr, temp_dir, whitted};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn the_shipped_bunny_is_closed_and_watertight_in_every_structure() {
    let o = whitted(&["audit", "scenes/meshes/bunny.obj", "--rays", "50000", "--accel", "all"], &repo());
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("0 open (boundary), 0 non-manifold; 1 of 1 meshes closed"), "{out}");
    for accel in ["brute", "bvh", "kdtree", "grid"] {
        assert!(out.lines().any(|l| l.starts_with(accel)), "{accel} missing:\n{out}");
    }
    assert!(out.contains("verdict      PASS"), "{out}");
}

#[test]
fn the_teapot_reports_its_open_edges_as_json() {
    let o = whitted(&["audit", "scenes/meshes/teapot.obj", "--rays", "20000", "--json"], &repo());
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["topology"]["triangles"], 992);
    assert!(v["topology"]["boundary_edges"].as_u64().unwrap() > 0);
    assert_eq!(v["verdict"], "WARN");
    for s in v["structures"].as_array().unwrap() {
        assert_eq!(s["leaked_rays"], 0, "{s}");
        assert_eq!(s["self_intersections"], 0, "{s}");
        assert!(s["probe_rays"].as_u64().unwrap() > 15_000, "{s}");
    }
}

#[test]
fn a_cube_with_a_missing_face_has_four_boundary_edges() {
    let dir = temp_dir("audit_hole");
    let path = dir.join("holed.obj");
    let mut obj = String::new();
    for i in 0..8 {
        obj += &format!("v {} {} {}\n", i & 1, (i >> 1) & 1, (i >> 2) & 1);
    }
    // Five of the six faces (the top, z = 1, is missing), wound outward.
    for q in [[1, 3, 4, 2], [1, 2, 6, 5], [3, 7, 8, 4], [1, 5, 7, 3], [2, 4, 8, 6]] {
        obj += &format!("f {} {} {}\nf {} {} {}\n", q[0], q[1], q[2], q[0], q[2], q[3]);
    }
    std::fs::write(&path, obj).unwrap();
    let o = whitted(&["audit", path.to_str().unwrap(), "--rays", "20000"], &repo());
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.contains("edges        4 open (boundary), 0 non-manifold; 0 of 1 meshes closed"), "{out}");
    assert!(out.contains("4 open (boundary) edges: the mesh has holes"), "{out}");
    assert!(out.contains("verdict      WARN"), "{out}");
}

#[test]
fn bad_arguments_and_missing_files() {
    let o = whitted(&["audit", "scenes/meshes/bunny.obj", "--rays", "0"], &repo());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = whitted(&["audit", "no/such/mesh.obj"], &repo());
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).starts_with("error: "), "{}", stderr(&o));
}
