//! Helpers shared by the benches: a seeded RNG and the README table of criterion medians.
#![allow(dead_code)]

#[path = "../../tests/support/seeded_rng.rs"]
mod seeded_rng;
#[allow(unused_imports)] // not every test crate that includes this module draws numbers
pub use seeded_rng::Rng;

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
