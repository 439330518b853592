//! Helpers shared by the `whitted` binary's integration tests.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]
#![allow(dead_code, reason = "each test binary uses its own subset")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the binary with `args` in `cwd`.
pub fn whitted(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_whitted")).args(args).current_dir(cwd).output().expect("the binary runs")
}

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The malformed-input corpus.
pub fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed")
}

/// A fresh folder for one test, named by the test binary, the process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "whitted-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The process's standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `render FILE -o x.png --quiet` plus `extra` on a malformed input and checks: exit
/// code 1, a last line on stderr starting with `error: ` and holding every expected
/// fragment, no panic, and no image written. Returns stderr.
pub fn check_rejected(file: &Path, extra: &[&str], expected: &[&str]) -> String {
    let out_dir = temp_dir("rejected");
    let name = file.file_name().unwrap().to_string_lossy();
    let mut args = vec!["render", file.to_str().unwrap(), "-o", "x.png", "--quiet"];
    args.extend_from_slice(extra);
    let o = whitted(&args, &out_dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{name}: exit code {:?}, stderr {err:?}", o.status.code());
    let last = err.trim_end().lines().last().unwrap_or("");
    assert!(last.starts_with("error: "), "{name}: {err:?}");
    assert!(!err.contains("panicked") && !err.contains("internal error"), "{name}: {err:?}");
    for e in expected {
        assert!(last.contains(e), "{name}: {last:?} should contain {e:?}");
    }
    assert!(!out_dir.join("x.png").exists(), "{name}: no image is written for bad input");
    err
}
