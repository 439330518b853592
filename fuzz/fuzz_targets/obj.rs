//! The OBJ and MTL readers on arbitrary text.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = whitted_formats::obj::parse_obj(Path::new("fuzz.obj"), text);
        let _ = whitted_formats::obj::parse_mtl(Path::new("fuzz.mtl"), text);
    }
});
