//! The PLY reader (ASCII and binary) on arbitrary bytes.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = whitted_formats::ply::parse_ply(Path::new("fuzz.ply"), data);
});
