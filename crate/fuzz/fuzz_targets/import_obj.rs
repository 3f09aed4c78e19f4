//! Fuzzes the OBJ and STL importers: any bytes give a mesh or an error, never a panic.
#![no_main]

use std::collections::BTreeMap;

use libfuzzer_sys::fuzz_target;
use topgen::io::{import, ImportOptions};

fuzz_target!(|data: &[u8]| {
    let options = ImportOptions::default();
    let _ = import(data, "fuzz.obj", &BTreeMap::new(), &options);
    let _ = import(data, "fuzz.stl", &BTreeMap::new(), &options);
});
