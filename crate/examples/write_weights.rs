//! Writes a weight file of the TopGen network (Sections 4.1-4.2) with seeded random weights,
//! for tests and benchmarks that need one before trained weights exist: the browser test
//! runs the network on WebGPU and the CPU with it (tests/run-web-tests.sh), and the CLI's
//! `--weights` reads it.
//!
//! `cargo run -p topgen --features model --example write_weights -- [tiny|small] [SEED] FILE`
//! (default small, seed 0).

use topgen::model::{Model, ModelConfig, ModelDevice};

fn main() -> topgen::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = || {
        topgen::Error::InvalidOption("usage: write_weights [tiny|small] [SEED] FILE".to_string())
    };
    let (path, rest) = args.split_last().ok_or_else(usage)?;
    let mut config = ModelConfig::small();
    let mut seed = 0;
    for arg in rest {
        match arg.as_str() {
            "tiny" => config = ModelConfig::tiny(),
            "small" => config = ModelConfig::small(),
            s => seed = s.parse().map_err(|_| usage())?,
        }
    }
    let model = Model::random(&config, seed, &ModelDevice::cpu())?;
    let bytes = model.to_bytes()?;
    std::fs::write(path, &bytes)
        .map_err(|e| topgen::Error::Export(format!("cannot write {path}: {e}")))?;
    println!("wrote {path} ({} bytes, seed {seed})", bytes.len());
    Ok(())
}
