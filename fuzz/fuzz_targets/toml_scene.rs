//! The TOML scene reader on arbitrary text: errors, never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(loaded) = whitted_formats::parse_scene(text, Path::new("/nonexistent/fuzz.toml"))
    {
        let _ = loaded.builder.build();
    }
});
