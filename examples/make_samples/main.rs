//! Writes the sample construction sites and their fleet files.
//!
//! Usage: `cargo run --example make_samples -- ifc_samples/` (the directory defaults to
//! `ifc_samples`). The output is deterministic; `tests/samples_regenerate.rs` checks that the
//! committed files match it byte for byte.

use std::path::PathBuf;
use std::process::ExitCode;

mod samples;

fn main() -> ExitCode {
    let dir = std::env::args_os()
        .nth(1)
        .map_or_else(|| PathBuf::from("ifc_samples"), PathBuf::from);
    match samples::write_all(&dir) {
        Ok(files) => {
            for file in files {
                println!("wrote {}", dir.join(file).display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
