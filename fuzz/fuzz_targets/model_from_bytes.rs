//! Fuzzes the IFC facade: any bytes must give a model or an error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(model) = sitefleet::ifc::Model::from_bytes(data, Path::new("fuzz.ifc")) {
        // Touch the derived data so its construction cannot be optimised away.
        let n: usize = model.products().iter().map(|p| p.shape.footprint.0.len()).sum();
        std::hint::black_box((n, model.warnings().len(), model.max_entity_id()));
    }
});
