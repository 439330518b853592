//! The pbrt-v4 reader on arbitrary text (Includes resolve into a folder that does not exist).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(loaded) = whitted_formats::pbrt::parse_pbrt(text, Path::new("/nonexistent/fuzz.pbrt"))
    {
        let _ = loaded.builder.build();
    }
});
