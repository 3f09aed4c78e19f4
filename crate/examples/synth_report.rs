//! How much room the synthetic data leaves the network (issue 6): per family and per
//! tessellation, the precision, recall and F1 of the classical structure lines (dihedral
//! threshold at the pipeline's default 30 degrees, TopGen Section 4.1's salient edges through
//! the default cleanup) against the exact labels, the grades and the generation time.
//!
//! Run with `cargo run -p topgen --example synth_report -- [COUNT] [SEED]`.

use std::collections::BTreeMap;
use std::time::Instant;

use topgen::synth::{self, SynthOptions};
use topgen::{lines, Options, Topology};

/// Counts of one group: samples, labelled edges, classical edges, both, grades, time.
#[derive(Default)]
struct Tally {
    samples: usize,
    labels: usize,
    classical: usize,
    both: usize,
    grades: [usize; 3],
    ms: f64,
}

impl Tally {
    fn add(&mut self, labels: usize, classical: usize, both: usize, grade: u8, ms: f64) {
        self.samples += 1;
        self.labels += labels;
        self.classical += classical;
        self.both += both;
        self.grades[grade as usize - 1] += 1;
        self.ms += ms;
    }

    fn row(&self, name: &str) {
        let p = self.both as f64 / self.classical.max(1) as f64;
        let r = self.both as f64 / self.labels.max(1) as f64;
        let f1 = if p + r > 0.0 {
            2.0 * p * r / (p + r)
        } else {
            0.0
        };
        println!(
            "{name:<16} {:>5} {:>8} {:>8} {:>6.3} {:>6.3} {:>6.3}   {:>3}/{:>3}/{:>3} {:>7.1}",
            self.samples,
            self.labels,
            self.classical,
            p,
            r,
            f1,
            self.grades[0],
            self.grades[1],
            self.grades[2],
            self.ms / self.samples.max(1) as f64
        );
    }
}

fn header(what: &str) {
    println!(
        "{what:<16} {:>5} {:>8} {:>8} {:>6} {:>6} {:>6}   {:>11} {:>7}",
        "n", "labels", "classic", "P", "R", "F1", "grade 1/2/3", "ms"
    );
}

fn main() -> topgen::Result<()> {
    let mut args = std::env::args().skip(1);
    let count: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(280);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(0);
    let tau = Options::default().sharp_angle_deg.to_radians();
    let options = SynthOptions::default();
    let mut by_family: BTreeMap<&str, Tally> = BTreeMap::new();
    let mut by_tessellation: BTreeMap<&str, Tally> = BTreeMap::new();
    let mut noisy = [Tally::default(), Tally::default()];
    let mut all = Tally::default();
    let started = Instant::now();
    for i in 0..count {
        let t = Instant::now();
        let s = synth::generate(seed, i, &options)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let topo = Topology::new(&s.mesh);
        let c = lines::classical(&s.mesh, &topo, tau)?;
        let labels = s.line_edges.iter().filter(|l| **l).count();
        let classical = c.edge_count();
        let both = s
            .line_edges
            .iter()
            .zip(&c.edge_mask)
            .filter(|(a, b)| **a && **b)
            .count();
        for tally in [
            by_family.entry(s.family.name()).or_default(),
            by_tessellation.entry(s.tessellation.name()).or_default(),
            &mut noisy[(s.noise > 0.0) as usize],
            &mut all,
        ] {
            tally.add(labels, classical, both, s.grade, ms);
        }
    }
    header("family");
    for (name, t) in &by_family {
        t.row(name);
    }
    println!();
    header("tessellation");
    for (name, t) in &by_tessellation {
        t.row(name);
    }
    println!();
    header("noise");
    noisy[0].row("none");
    noisy[1].row("noisy");
    all.row("all");
    println!(
        "{count} samples (seed {seed}) in {:.1} s, {:.1} ms per sample",
        started.elapsed().as_secs_f64(),
        started.elapsed().as_secs_f64() * 1e3 / count.max(1) as f64
    );
    Ok(())
}
