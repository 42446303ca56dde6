//! Helpers shared by the benches: a seeded RNG and the README table of criterion medians.
#![allow(dead_code)]

use marc_ik::{ARM_DOF, ArmModel};

/// SplitMix64: small, seeded, the same sequence everywhere.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn config(&mut self, arm: &ArmModel<f64>) -> [f64; ARM_DOF] {
        let mut q = [0.0; ARM_DOF];
        for (x, (lo, hi)) in q.iter_mut().zip(arm.lower_limits().iter().zip(arm.upper_limits())) {
            *x = self.uniform(*lo, *hi);
        }
        q
    }
}

/// Median (ns) of a criterion benchmark from its `estimates.json`, if it ran.
fn median_ns(group: &str, id: &str) -> Option<f64> {
    let dir = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let path = format!("{dir}/criterion/{group}/{id}/new/estimates.json");
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["median"]["point_estimate"].as_f64()
}

fn human(ns: f64) -> String {
    if ns < 1e3 { format!("{ns:.0} ns") } else { format!("{:.2} µs", ns / 1e3) }
}

/// Prints a Markdown table of medians; `ratio` = (ours, peer) adds the speed-up line.
pub fn median_table(group: &str, rows: &[(&str, &str)], ratio: Option<(&str, &str)>) {
    println!("\n| {group} benchmark | median |\n|---|---|");
    for (id, label) in rows {
        match median_ns(group, id) {
            Some(ns) => println!("| {label} | {} |", human(ns)),
            None => println!("| {label} | (not run) |"),
        }
    }
    if let Some((ours, peer)) = ratio
        && let (Some(a), Some(b)) = (median_ns(group, ours), median_ns(group, peer))
    {
        println!("\n{peer} / {ours}: {:.1}x", b / a);
    }
}
