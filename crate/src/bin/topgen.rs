//! The `topgen` command line: parses options, reads files, calls the pipeline, writes
//! results. No logic of its own (DESIGN.md, "Rules of the house").

#[cfg(not(target_arch = "wasm32"))]
mod cli;

#[cfg(not(target_arch = "wasm32"))]
fn main() -> std::process::ExitCode {
    cli::main()
}

/// The CLI is native only; the wasm build of the crate exposes `wasm.rs` instead.
#[cfg(target_arch = "wasm32")]
fn main() {}
