//! Fuzzes the glTF importer: any bytes, read as `.glb` and as `.gltf`, must give a mesh or
//! an error, never a panic or a hang.
#![no_main]

use std::collections::BTreeMap;

use libfuzzer_sys::fuzz_target;
use topgen::io::{import, ImportOptions};

fuzz_target!(|data: &[u8]| {
    let side = BTreeMap::from([("b.bin".to_string(), data.to_vec())]);
    let options = ImportOptions::default();
    let _ = import(data, "fuzz.glb", &side, &options);
    let _ = import(data, "fuzz.gltf", &side, &options);
});
