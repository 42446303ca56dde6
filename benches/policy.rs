//! Policy benchmarks: one forward pass of the 64 → 64 → 64 → 7 (arm) and 64 → 64 → 64 → 8
//! (wheels) MLPs read in place from little-endian bytes, our `tanh` against the platform's
//! `f32::tanh` (one value, and a 64-wide layer), the observation normaliser and the action
//! decoder. Weights and inputs are seeded; prints a Markdown table of medians for the README.
//!
//! Run: `cargo bench --bench policy` (add `-- --quick` for a shorter run).

use std::hint::black_box;

use criterion::Criterion;
use marc_controller::policy::{ActionDecoder, Mlp, MlpScratch, Normalizer, tanh, write_le_f32s};

mod support;
use support::{Rng, median_table};

const IN: usize = 64;
const H: usize = 64;
/// Inputs cycled through, so that the branch predictor does not learn one input.
const INPUTS: usize = 256;

/// Little-endian bytes of `count` weights uniform in ±1/√fan_in (the scale an initialised or
/// trained layer has: pre-activations of order 1, so tanh sees its whole range).
fn params<const I: usize, const O: usize>(rng: &mut Rng) -> Vec<u8> {
    let mut values = Vec::with_capacity(Mlp::<I, H, O>::PARAM_COUNT);
    for span in Mlp::<I, H, O>::LAYOUT {
        let fan_in = if span.offset == 0 { I } else { H } as f64;
        let bound = 1.5 / fan_in.sqrt();
        values.extend((0..span.len).map(|_| rng.uniform(-bound, bound) as f32));
    }
    let mut bytes = vec![0u8; 4 * values.len()];
    write_le_f32s(&values, &mut bytes).expect("sized");
    bytes
}

fn inputs<const N: usize>(rng: &mut Rng, lo: f64, hi: f64) -> Vec<[f32; N]> {
    (0..INPUTS).map(|_| std::array::from_fn(|_| rng.uniform(lo, hi) as f32)).collect()
}

fn le(values: &[f32]) -> Vec<u8> {
    let mut bytes = vec![0u8; 4 * values.len()];
    write_le_f32s(values, &mut bytes).expect("sized");
    bytes
}

fn main() {
    let mut rng = Rng::new(0x9011_C700);
    let arm_bytes = params::<IN, 7>(&mut rng);
    let wheel_bytes = params::<IN, 8>(&mut rng);
    let arm = Mlp::<IN, H, 7>::from_le_bytes(&arm_bytes).expect("arm policy");
    let wheels = Mlp::<IN, H, 8>::from_le_bytes(&wheel_bytes).expect("wheel policy");
    let xs = inputs::<IN>(&mut rng, -3.0, 3.0);
    let pre = inputs::<H>(&mut rng, -4.0, 4.0);
    let mean: Vec<f32> = (0..IN).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
    let std: Vec<f32> = (0..IN).map(|_| rng.uniform(0.1, 2.0) as f32).collect();
    let (mean, std) = (le(&mean), le(&std));
    let norm = Normalizer::<IN>::new(&mean, &std).expect("normaliser");
    let scale = le(&[0.148, 0.148, 0.175, 0.131, 0.227, 0.236, 0.236]); // rad per 0.1 s step
    let decoder = ActionDecoder::<7>::new(&scale).expect("decoder");
    let means = inputs::<7>(&mut rng, -2.0, 2.0);

    let mut c = Criterion::default().configure_from_args();
    let mut g = c.benchmark_group("policy");
    let mut scratch = MlpScratch::<H>::new();
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % INPUTS;
        i
    };
    g.bench_function("forward_64_64_64_7", |b| b.iter(|| arm.forward(black_box(&xs[next()]), &mut scratch)));
    g.bench_function("forward_64_64_64_8", |b| {
        b.iter(|| wheels.forward(black_box(&xs[next()]), &mut scratch))
    });
    g.bench_function("tanh_ours_1", |b| b.iter(|| tanh(black_box(pre[next()][0]))));
    g.bench_function("tanh_std_1", |b| b.iter(|| black_box(pre[next()][0]).tanh()));
    g.bench_function("tanh_ours_x64", |b| b.iter(|| black_box(&pre[next()]).map(tanh)));
    g.bench_function("tanh_std_x64", |b| b.iter(|| black_box(&pre[next()]).map(f32::tanh)));
    g.bench_function("normalize_64", |b| b.iter(|| norm.apply(black_box(&xs[next()]))));
    g.bench_function("decode_7", |b| b.iter(|| decoder.decode(black_box(&means[next()]))));
    g.finish();
    c.final_summary();

    median_table(
        "policy",
        &[
            ("forward_64_64_64_7", "MLP forward 64 → 64 → 64 → 7 (arm), weights read in place"),
            ("forward_64_64_64_8", "MLP forward 64 → 64 → 64 → 8 (wheels)"),
            ("tanh_ours_1", "policy::tanh, one value"),
            ("tanh_std_1", "f32::tanh (platform libm), one value"),
            ("tanh_ours_x64", "policy::tanh, 64 values"),
            ("tanh_std_x64", "f32::tanh (platform libm), 64 values"),
            ("normalize_64", "Normalizer::apply, 64 entries"),
            ("decode_7", "ActionDecoder::decode, 7 entries"),
        ],
        Some(("tanh_ours_x64", "tanh_std_x64")),
    );
}
