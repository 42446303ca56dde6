//! A quick training run printing one line per update (a debugging aid; `marc train` is the tool).
use marc_sim::train::config::TrainConfig;
use marc_sim::train::trainer::Trainer;
fn main() {
    let task = std::env::args().nth(1).unwrap_or("bolt-pick-place".into());
    let steps: u64 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(200_000);
    let mut c = TrainConfig::from_file(&TrainConfig::shipped_path(&task)).expect("config");
    c.total_steps = steps;
    let mut t = Trainer::new(c).expect("trainer");
    let start = std::time::Instant::now();
    while !t.finished() {
        let s = t.update();
        if t.updates().is_multiple_of(10) {
            println!(
                "{:>8} steps {:>6.0}/s ep {:>3} ret {:?} pick {:?} place {:?} loss {:?}",
                s.env_steps,
                s.env_steps as f64 / start.elapsed().as_secs_f64(),
                s.episodes,
                s.mean_return,
                s.pick_rate,
                s.place_rate,
                s.losses
            );
        }
    }
}
