//! The policy runtime: the forward pass against an independent f64 reference, the parameter
//! layout on hand-computed networks, every `ParamError` with its location, `tanh` (error bound,
//! monotonicity, symmetry, limits), normalisation, action decoding, and golden hashes that pin
//! the output bits (the same at opt-level 1 and 3, and on the Cortex-M4F: only `+ × /`).

#![allow(clippy::needless_range_loop)] // index loops mirror the formulas they check

mod support;

use marc_controller::policy::{
    ActionDecoder, BufferTooSmall, LANES, LeF32s, Mlp, MlpScratch, NonFiniteInput, Normalizer, OBS_CLIP,
    ParamError, TANH_MAX_ABS_ERROR, Tensor, dot, tanh, write_le_f32s,
};
use support::Rng;

// ---------------------------------------------------------------------------------------------
// Helpers

fn le(values: &[f32]) -> Vec<u8> {
    let mut bytes = vec![0u8; 4 * values.len()];
    assert_eq!(write_le_f32s(values, &mut bytes), Ok(bytes.len()));
    bytes
}

/// The six tensors of an `IN → H → H → OUT` network as plain f32 vectors (the trainer's view).
struct Params {
    w1: Vec<f32>,
    b1: Vec<f32>,
    w2: Vec<f32>,
    b2: Vec<f32>,
    w3: Vec<f32>,
    b3: Vec<f32>,
}

impl Params {
    /// Weights uniform in ±1.5/√fan_in and biases in ±0.5: pre-activations of order 1, so the
    /// whole range of tanh is exercised (some units saturate, most do not).
    fn random(rng: &mut Rng, inp: usize, h: usize, out: usize) -> Self {
        let mut u = |n: usize, bound: f64| -> Vec<f32> {
            (0..n).map(|_| rng.uniform(-bound, bound) as f32).collect()
        };
        let (si, sh) = (1.5 / (inp as f64).sqrt(), 1.5 / (h as f64).sqrt());
        Self {
            w1: u(h * inp, si),
            b1: u(h, 0.5),
            w2: u(h * h, sh),
            b2: u(h, 0.5),
            w3: u(out * h, sh),
            b3: u(out, 0.5),
        }
    }

    /// The blob in the documented order W1 b1 W2 b2 W3 b3.
    fn blob(&self) -> Vec<u8> {
        let all: Vec<f32> = [&self.w1, &self.b1, &self.w2, &self.b2, &self.w3, &self.b3]
            .into_iter()
            .flat_map(|t| t.iter().copied())
            .collect();
        le(&all)
    }
}

/// Independent reference: f64 plain loops, `libm::tanh`, the layout written out by hand.
fn reference(p: &Params, x: &[f32], h: usize, out: usize) -> Vec<f64> {
    let layer = |w: &[f32], b: &[f32], x: &[f64], rows: usize, act: bool| -> Vec<f64> {
        (0..rows)
            .map(|r| {
                let mut s = b[r] as f64;
                for (c, xc) in x.iter().enumerate() {
                    s += w[r * x.len() + c] as f64 * xc;
                }
                if act { libm::tanh(s) } else { s }
            })
            .collect()
    };
    let x: Vec<f64> = x.iter().map(|&v| v as f64).collect();
    let h1 = layer(&p.w1, &p.b1, &x, h, true);
    let h2 = layer(&p.w2, &p.b2, &h1, h, true);
    layer(&p.w3, &p.b3, &h2, out, false)
}

/// FNV-1a 64 over the little-endian bits of f32 values.
struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn f32s(&mut self, values: &[f32]) {
        for v in values {
            for b in v.to_bits().to_le_bytes() {
                self.0 ^= b as u64;
                self.0 = self.0.wrapping_mul(0x0000_0100_0000_01B3);
            }
        }
    }
}

fn f32_range(lo: f32, hi: f32, stride: u32) -> impl Iterator<Item = f32> {
    (lo.to_bits()..=hi.to_bits()).step_by(stride as usize).map(f32::from_bits)
}

// ---------------------------------------------------------------------------------------------
// Forward pass

fn max_error_vs_reference<const IN: usize, const H: usize, const OUT: usize>(seed: u64, cases: usize) -> f64 {
    let mut rng = Rng::new(seed);
    let mut worst = 0.0f64;
    let mut scratch = MlpScratch::<H>::new();
    for _ in 0..cases {
        let p = Params::random(&mut rng, IN, H, OUT);
        let blob = p.blob();
        let net = Mlp::<IN, H, OUT>::from_le_bytes(&blob).expect("valid params");
        for _ in 0..8 {
            let x: [f32; IN] = std::array::from_fn(|_| rng.uniform(-3.0, 3.0) as f32);
            let got = net.forward(&x, &mut scratch);
            let want = reference(&p, &x, H, OUT);
            for (g, w) in got.iter().zip(&want) {
                worst = worst.max((*g as f64 - w).abs());
            }
        }
    }
    worst
}

/// Tolerance against the f64 reference: f32 rounding of the dot products (a few 2⁻²⁴ relative
/// to the sum of |terms|) plus tanh's 1.6e-7 per hidden unit, propagated through layers of gain
/// about 1.5. Measured worst case over 200 networks × 8 inputs: 2.9e-7 (64 → 64 → 64 → 7) and
/// 3.0e-7 (13 → 21 → 21 → 3, 7 → 9 → 9 → 11).
const FORWARD_TOL: f64 = 1e-6;

#[test]
fn forward_matches_f64_reference_64_64_64_7() {
    let e = max_error_vs_reference::<64, 64, 7>(0x9011_0001, 200);
    println!("64-64-64-7: max |f32 forward - f64 reference| = {e:.3e}");
    assert!(e < FORWARD_TOL, "{e:.3e}");
}

#[test]
fn forward_matches_f64_reference_odd_sizes() {
    // Sizes that are not multiples of the 8 lanes or the 8-row block: tails everywhere.
    let e = max_error_vs_reference::<13, 21, 3>(0x9011_0002, 100)
        .max(max_error_vs_reference::<7, 9, 11>(0x9011_0003, 100));
    println!("odd sizes: max |f32 forward - f64 reference| = {e:.3e}");
    assert!(e < FORWARD_TOL, "{e:.3e}");
}

/// The trainer's path: the same network computed from plain f32 vectors with the public `dot`
/// and `tanh` gives the deployment bits exactly.
#[test]
fn forward_equals_public_dot_and_tanh_bit_for_bit() {
    fn trainer(p: &Params, x: &[f32], h: usize) -> Vec<f32> {
        let layer = |w: &[f32], b: &[f32], x: &[f32], act: bool| -> Vec<f32> {
            w.chunks_exact(x.len())
                .zip(b)
                .map(|(row, b)| {
                    let s = dot(row, x) + b;
                    if act { tanh(s) } else { s }
                })
                .collect()
        };
        let h1 = layer(&p.w1, &p.b1, x, true);
        let h2 = layer(&p.w2, &p.b2, &h1, true);
        assert_eq!(h2.len(), h);
        layer(&p.w3, &p.b3, &h2, false)
    }
    let mut rng = Rng::new(0x9011_0004);
    let mut scratch = MlpScratch::<64>::new();
    for _ in 0..50 {
        let p = Params::random(&mut rng, 64, 64, 7);
        let blob = p.blob();
        let net = Mlp::<64, 64, 7>::from_le_bytes(&blob).unwrap();
        let x: [f32; 64] = std::array::from_fn(|_| rng.uniform(-3.0, 3.0) as f32);
        let got = net.forward(&x, &mut scratch);
        let want = trainer(&p, &x, 64);
        assert_eq!(got.map(f32::to_bits).to_vec(), want.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    }
    let mut rng = Rng::new(0x9011_0005);
    let mut scratch = MlpScratch::<21>::new();
    for _ in 0..50 {
        let p = Params::random(&mut rng, 13, 21, 3);
        let blob = p.blob();
        let net = Mlp::<13, 21, 3>::from_le_bytes(&blob).unwrap();
        let x: [f32; 13] = std::array::from_fn(|_| rng.uniform(-3.0, 3.0) as f32);
        let got = net.forward(&x, &mut scratch);
        let hidden: Vec<u32> = scratch.hidden2().iter().map(|v| v.to_bits()).collect();
        assert_eq!(hidden.len(), 21);
        assert_eq!(
            got.map(f32::to_bits).to_vec(),
            trainer(&p, &x, 21).iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
    }
}

/// `dot` is exactly the documented order: eight lane sums from +0.0, the fixed tree, the tail.
#[test]
fn dot_follows_the_documented_order() {
    let mut rng = Rng::new(0x9011_0006);
    for n in 0..40 {
        let w: Vec<f32> = (0..n).map(|_| rng.uniform(-1e3, 1e3) as f32).collect();
        let x: Vec<f32> = (0..n).map(|_| rng.uniform(-1e-3, 1e3) as f32).collect();
        let mut s = [0.0f32; LANES];
        let full = n / LANES * LANES;
        for i in 0..full {
            s[i % LANES] += w[i] * x[i];
        }
        let mut tail = 0.0f32;
        for i in full..n {
            tail += w[i] * x[i];
        }
        let want = (((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))) + tail;
        assert_eq!(dot(&w, &x).to_bits(), want.to_bits(), "n = {n}");
        // Shorter of the two lengths.
        let mut longer = x.clone();
        longer.push(5.0);
        assert_eq!(dot(&w, &longer).to_bits(), want.to_bits());
    }
}

// ---------------------------------------------------------------------------------------------
// Layout, on hand-computed networks

#[test]
fn layout_table() {
    type Arm<'a> = Mlp<'a, 64, 64, 7>;
    assert_eq!(Arm::PARAM_COUNT, 4096 + 64 + 4096 + 64 + 448 + 7);
    assert_eq!(Arm::PARAM_BYTES, 35_100);
    let spans = Arm::LAYOUT.map(|s| (s.tensor, s.offset, s.len));
    assert_eq!(
        spans,
        [
            (Tensor::W1, 0, 4096),
            (Tensor::B1, 4096, 64),
            (Tensor::W2, 4160, 4096),
            (Tensor::B2, 8256, 64),
            (Tensor::W3, 8320, 448),
            (Tensor::B3, 8768, 7),
        ]
    );
    assert_eq!(Mlp::<2, 3, 1>::PARAM_COUNT, 6 + 3 + 9 + 3 + 3 + 1);
}

/// Below 2⁻¹² tanh is the identity (exactly), so a network whose activations stay that small is
/// linear and its output can be computed by hand, exactly, in units of u = 2⁻²⁰. Any other
/// layout (column-major weights, biases elsewhere, swapped layers) gives another number.
#[test]
fn tiny_network_in_the_linear_regime() {
    let u = 2f32.powi(-20);
    #[rustfmt::skip]
    let params = [
        1.0, 2.0, 3.0, 4.0, 5.0, 6.0,            // W1 [3][2]: rows (1 2) (3 4) (5 6)
        1.0 * u, 2.0 * u, 3.0 * u,               // b1
        1.0, 0.0, -1.0, 2.0, 1.0, 0.0, 0.0, 1.0, 1.0, // W2 [3][3]
        -u, u, 2.0 * u,                          // b2
        1.0, -2.0, 3.0,                          // W3 [1][3]
        7.0 * u,                                 // b3
    ];
    let blob = le(&params);
    let net = Mlp::<2, 3, 1>::from_le_bytes(&blob).unwrap();
    let mut scratch = MlpScratch::new();
    let out = net.forward(&[1.0 * u, 2.0 * u], &mut scratch);
    // h1 = W1 x + b1 = (1+4+1, 3+8+2, 5+12+3) u = (6, 13, 20) u
    assert_eq!(scratch.hidden1(), &[6.0 * u, 13.0 * u, 20.0 * u]);
    // h2 = W2 h1 + b2 = (6-20-1, 12+13+1, 13+20+2) u = (-15, 26, 35) u
    assert_eq!(scratch.hidden2(), &[-15.0 * u, 26.0 * u, 35.0 * u]);
    // out = W3 h2 + b3 = (-15 - 52 + 105 + 7) u = 45 u
    assert_eq!(out, [45.0 * u]);
}

/// Large pre-activations saturate tanh to exactly ±1, which pins that both hidden layers are
/// squashed and the output layer is not (its value 6.5 is outside [-1, 1]).
#[test]
fn tiny_network_saturated() {
    #[rustfmt::skip]
    let params = [
        20.0, 0.0, 0.0, -20.0, 20.0, 20.0,       // W1
        0.0, 0.0, -100.0,                        // b1: the third unit is driven to -1
        1.0, 1.0, 1.0, 30.0, 0.0, 0.0, 0.0, 0.0, 0.0, // W2
        50.0, 0.0, -40.0,                        // b2
        2.0, 3.0, 4.5,                           // W3
        0.0,                                     // b3
    ];
    let blob = le(&params);
    let net = Mlp::<2, 3, 1>::from_le_bytes(&blob).unwrap();
    let mut scratch = MlpScratch::new();
    let out = net.forward(&[1.0, 1.0], &mut scratch);
    // h1 = tanh(20, -20, 40 - 100) = (1, -1, -1)
    assert_eq!(scratch.hidden1(), &[1.0, -1.0, -1.0]);
    // h2 = tanh(1 - 1 - 1 + 50, 30, -40) = (1, 1, -1)
    assert_eq!(scratch.hidden2(), &[1.0, 1.0, -1.0]);
    // out = 2 + 3 - 4.5 = 0.5; with a third weight of -4.5 it would be 9.5: check both signs
    assert_eq!(out, [0.5]);
    let mut flipped = params;
    flipped[23] = -4.5;
    let blob = le(&flipped);
    let out = Mlp::<2, 3, 1>::from_le_bytes(&blob).unwrap().forward(&[1.0, 1.0], &mut scratch);
    assert_eq!(out, [9.5]);
}

// ---------------------------------------------------------------------------------------------
// Every ParamError, with its location

#[test]
fn mlp_wrong_length() {
    type Tiny<'a> = Mlp<'a, 2, 3, 1>;
    let blob = le(&[0.0; 25]);
    for len in [0, 99, 96] {
        let e = Tiny::from_le_bytes(&blob[..len]).unwrap_err();
        assert_eq!(e, ParamError::WrongLength { tensor: Tensor::MlpParams, expected: 100, found: len });
    }
    let mut long = blob.clone();
    long.extend_from_slice(&[0; 4]);
    assert_eq!(
        Tiny::from_le_bytes(&long).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::MlpParams, expected: 100, found: 104 }
    );
    assert_eq!(
        Tiny::from_le_bytes(&blob[..99]).unwrap_err().to_string(),
        "tensor mlp_params: expected 100 bytes, found 99"
    );
}

#[test]
fn mlp_non_finite_names_tensor_and_index() {
    type Arm<'a> = Mlp<'a, 64, 64, 7>;
    let base = vec![0.25f32; Arm::PARAM_COUNT];
    for span in Arm::LAYOUT {
        for index in [0, span.len / 2 + 1, span.len - 1] {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let mut p = base.clone();
                p[span.offset + index] = bad;
                let blob = le(&p);
                let e = Arm::from_le_bytes(&blob).unwrap_err();
                assert_eq!(e, ParamError::NonFinite { tensor: span.tensor, index }, "{bad} in {span:?}");
            }
        }
    }
    let mut p = base.clone();
    p[Arm::LAYOUT[2].offset + 17] = f32::NAN;
    let blob = le(&p);
    let e = Arm::from_le_bytes(&blob).unwrap_err();
    assert_eq!(e, ParamError::NonFinite { tensor: Tensor::W2, index: 17 });
    assert_eq!(e.to_string(), "tensor w2: value 17 is not finite");
    // The first bad value is reported when there are several.
    p[Arm::LAYOUT[0].offset + 5] = f32::INFINITY;
    let blob = le(&p);
    assert_eq!(
        Arm::from_le_bytes(&blob).unwrap_err(),
        ParamError::NonFinite { tensor: Tensor::W1, index: 5 }
    );
    // The valid blob is accepted and the views see the right tensors.
    let blob = le(&base);
    let net = Arm::from_le_bytes(&blob).unwrap();
    for span in Arm::LAYOUT {
        let view = net.tensor(span.tensor).unwrap();
        assert_eq!((view.tensor(), view.len()), (span.tensor, span.len));
    }
    assert!(net.tensor(Tensor::ObsMean).is_none());
}

#[test]
fn le_f32s_errors_and_accessors() {
    let bytes = le(&[1.0, 2.0, 3.0]);
    assert_eq!(
        LeF32s::new(Tensor::B1, &bytes[..11], 3).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::B1, expected: 12, found: 11 }
    );
    assert_eq!(
        LeF32s::new(Tensor::B1, &bytes, 2).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::B1, expected: 8, found: 12 }
    );
    assert_eq!(
        LeF32s::new(Tensor::B1, &bytes, usize::MAX).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::B1, expected: usize::MAX, found: 12 }
    );
    let v = LeF32s::new(Tensor::B1, &bytes, 3).unwrap();
    assert_eq!(v.iter().collect::<Vec<_>>(), [1.0, 2.0, 3.0]);
    assert_eq!((v.len(), v.is_empty(), v.get(2), v.get(3)), (3, false, Some(3.0), None));
    assert_eq!(format!("{v:?}"), "LeF32s { tensor: B1, len: 3 }");
    // Unaligned bytes are fine: nothing needs 4-byte alignment.
    let mut shifted = vec![0u8];
    shifted.extend_from_slice(&bytes);
    assert_eq!(LeF32s::new(Tensor::B1, &shifted[1..], 3).unwrap().iter().sum::<f32>(), 6.0);
    // Writer: too small a buffer is an error, and nothing is written.
    let mut buf = [0xAAu8; 7];
    assert_eq!(write_le_f32s(&[1.0, 2.0], &mut buf), Err(BufferTooSmall { needed: 8, available: 7 }));
    assert_eq!(buf, [0xAA; 7]);
    assert_eq!(
        BufferTooSmall { needed: 8, available: 7 }.to_string(),
        "buffer too small: 8 bytes needed, 7 available"
    );
    assert_eq!(write_le_f32s(&[], &mut []), Ok(0));
}

#[test]
fn normalizer_errors() {
    let mean = le(&[0.0, 1.0, 2.0]);
    let std = le(&[1.0, 2.0, 4.0]);
    assert_eq!(
        Normalizer::<3>::new(&mean[..8], &std).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::ObsMean, expected: 12, found: 8 }
    );
    assert_eq!(
        Normalizer::<4>::new(&mean, &std).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::ObsMean, expected: 16, found: 12 }
    );
    assert_eq!(
        Normalizer::<3>::new(&mean, &std[..8]).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::ObsStd, expected: 12, found: 8 }
    );
    let bad_mean = le(&[0.0, f32::NAN, 2.0]);
    assert_eq!(
        Normalizer::<3>::new(&bad_mean, &std).unwrap_err(),
        ParamError::NonFinite { tensor: Tensor::ObsMean, index: 1 }
    );
    for (values, err) in [
        ([1.0, 2.0, f32::INFINITY], ParamError::NonFinite { tensor: Tensor::ObsStd, index: 2 }),
        ([1.0, 0.0, 1.0], ParamError::NotPositive { tensor: Tensor::ObsStd, index: 1 }),
        ([1.0, 1.0, -0.0], ParamError::NotPositive { tensor: Tensor::ObsStd, index: 2 }),
        ([-1.0, 1.0, 1.0], ParamError::NotPositive { tensor: Tensor::ObsStd, index: 0 }),
    ] {
        assert_eq!(Normalizer::<3>::new(&mean, &le(&values)).unwrap_err(), err);
    }
    assert_eq!(
        ParamError::NotPositive { tensor: Tensor::ObsStd, index: 1 }.to_string(),
        "tensor obs_std: value 1 must be > 0"
    );
}

#[test]
fn action_decoder_errors() {
    assert_eq!(
        ActionDecoder::<2>::new(&le(&[0.1, 0.2, 0.3])).unwrap_err(),
        ParamError::WrongLength { tensor: Tensor::ActionScale, expected: 8, found: 12 }
    );
    for (values, err) in [
        ([0.1, f32::NAN], ParamError::NonFinite { tensor: Tensor::ActionScale, index: 1 }),
        ([0.0, 0.1], ParamError::NotPositive { tensor: Tensor::ActionScale, index: 0 }),
        ([0.1, -0.1], ParamError::NotPositive { tensor: Tensor::ActionScale, index: 1 }),
    ] {
        assert_eq!(ActionDecoder::<2>::new(&le(&values)).unwrap_err(), err);
    }
}

// ---------------------------------------------------------------------------------------------
// Normalisation and decoding

#[test]
fn normalizer_formula_clamp_and_bad_input() {
    let (m, s) = ([0.5f32, -1.0, 3.0, 0.0], [0.1f32, 2.0, 1e-3, 3.0]);
    let (mean, std) = (le(&m), le(&s));
    let norm = Normalizer::<4>::new(&mean, &std).unwrap();
    assert_eq!(norm.mean().get(1), Some(-1.0));
    assert_eq!(norm.std().get(3), Some(3.0));
    let mut rng = Rng::new(0x9011_0007);
    for _ in 0..1000 {
        let raw: [f32; 4] = std::array::from_fn(|_| rng.uniform(-5.0, 5.0) as f32);
        let z = norm.apply(&raw).unwrap();
        for j in 0..4 {
            let want = ((raw[j] - m[j]) / s[j]).clamp(-OBS_CLIP, OBS_CLIP);
            assert_eq!(z[j].to_bits(), want.to_bits());
        }
    }
    // Extreme finite inputs clamp (even when x − mean overflows to infinity), never NaN.
    let z = norm.apply(&[f32::MAX, -f32::MAX, 3.0 + 0.02, f32::MIN_POSITIVE]).unwrap();
    assert_eq!(z, [OBS_CLIP, -OBS_CLIP, OBS_CLIP, f32::MIN_POSITIVE / 3.0]);
    let mean_big = le(&[-f32::MAX]);
    let std_one = le(&[1.0]);
    let n1 = Normalizer::<1>::new(&mean_big, &std_one).unwrap();
    assert_eq!(n1.apply(&[f32::MAX]).unwrap(), [OBS_CLIP]);
    // Non-finite input: refused with the index of the first bad entry.
    assert_eq!(norm.apply(&[0.0, f32::NAN, f32::INFINITY, 0.0]), Err(NonFiniteInput { index: 1 }));
    assert_eq!(norm.apply(&[0.0, 0.0, 0.0, f32::NEG_INFINITY]), Err(NonFiniteInput { index: 3 }));
    assert_eq!(NonFiniteInput { index: 3 }.to_string(), "observation entry 3 is not finite");
}

#[test]
fn action_decoder_squashes_scales_and_reports_non_finite() {
    // Joint speed limits (°/s) of the iiwa × 0.1 s decision period, in rad.
    let limits_deg = [85.0f32, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0];
    let scale: Vec<f32> = limits_deg.iter().map(|d| d.to_radians() * 0.1).collect();
    let bytes = le(&scale);
    let dec = ActionDecoder::<7>::new(&bytes).unwrap();
    assert_eq!(dec.scale().len(), 7);
    let mut rng = Rng::new(0x9011_0008);
    for _ in 0..1000 {
        let mean: [f32; 7] = std::array::from_fn(|_| rng.uniform(-20.0, 20.0) as f32);
        let a = dec.decode(&mean);
        assert!(a.is_clean() && a.first_non_finite.is_none());
        for j in 0..7 {
            assert_eq!(a.command[j].to_bits(), (tanh(mean[j]) * scale[j]).to_bits());
            assert!(a.command[j].abs() <= scale[j]);
        }
    }
    let a = dec.decode(&[f32::MAX, f32::NAN, 0.0, f32::INFINITY, -1e30, f32::NEG_INFINITY, -0.5]);
    assert_eq!((a.first_non_finite, a.non_finite_count, a.is_clean()), (Some(1), 3, false));
    assert_eq!(a.command[0], scale[0]);
    assert_eq!(a.command[4], -scale[4]);
    assert_eq!([a.command[1], a.command[3], a.command[5]], [0.0; 3]);
    assert_eq!(a.command[6], tanh(-0.5) * scale[6]);
}

// ---------------------------------------------------------------------------------------------
// tanh

/// Every f32 in [0.5, 1.25] (where the worst case lives, 10.5 M values), every 7th f32 from 2⁻¹²
/// to 10, and every f32 in the last two binades before saturation.
fn tanh_sweep() -> impl Iterator<Item = f32> {
    f32_range(0.5, 1.25, 1).chain(f32_range(1.0 / 4096.0, 10.0, 7)).chain(f32_range(4.0, 9.0, 1))
}

#[test]
fn tanh_error_bound_dense_sweep() {
    let (mut worst, mut at, mut n) = (0.0f64, 0.0f32, 0usize);
    for x in tanh_sweep() {
        let e = (tanh(x) as f64 - libm::tanh(x as f64)).abs();
        if e > worst {
            (worst, at) = (e, x);
        }
        n += 1;
    }
    println!("tanh: max abs error {worst:.4e} at x = {at} over {n} inputs");
    assert!(worst <= TANH_MAX_ABS_ERROR as f64, "{worst:.4e} at {at}");
    assert!(worst > 1.4e-7, "the stated bound should be tight: {worst:.4e}");
}

/// Non-decreasing, odd bit for bit and bounded by 1 over the consecutive inputs of `xs`.
fn check_monotone_odd_bounded(xs: impl Iterator<Item = f32>) {
    let mut prev: Option<f32> = None;
    for x in xs {
        let y = tanh(x);
        if let Some(p) = prev {
            assert!(y >= p, "tanh({x}) = {y} < {p}");
        }
        assert!(y.abs() <= 1.0);
        assert_eq!(tanh(-x).to_bits(), (-y).to_bits(), "odd at {x}");
        prev = Some(y);
    }
}

#[test]
fn tanh_monotone_odd_and_bounded() {
    // Stride 1 over [2⁻¹³, 2⁻¹¹] (where the identity region joins the formula), over [0.5, 1.25]
    // and over [4, 10] (the approach to exactly 1.0); every 7th f32 from 2⁻¹² to 10.
    check_monotone_odd_bounded(f32_range(1.0 / 8192.0, 1.0 / 2048.0, 1));
    check_monotone_odd_bounded(f32_range(0.5, 1.25, 1));
    check_monotone_odd_bounded(f32_range(1.0 / 4096.0, 10.0, 7));
    check_monotone_odd_bounded(f32_range(4.0, 10.0, 1));
}

#[test]
fn tanh_limits_and_tiny_values() {
    assert_eq!(tanh(f32::INFINITY), 1.0);
    assert_eq!(tanh(f32::NEG_INFINITY), -1.0);
    assert_eq!(tanh(f32::MAX), 1.0);
    assert_eq!(tanh(8.6716), 1.0);
    assert!(tanh(8.6) < 1.0);
    assert_eq!(tanh(f32::NAN).to_bits(), f32::NAN.to_bits());
    assert_eq!(tanh(f32::from_bits(0xFFC0_1234)).to_bits(), f32::NAN.to_bits());
    assert_eq!(tanh(0.0).to_bits(), 0.0f32.to_bits());
    assert_eq!(tanh(-0.0).to_bits(), (-0.0f32).to_bits());
    // |x| < 2⁻¹²: exactly x, which is the correctly rounded tanh there.
    for x in f32_range(f32::from_bits(1), 1.0 / 4096.0, 9973).chain([f32::MIN_POSITIVE, 1e-30, 2.4e-4]) {
        assert_eq!(tanh(x), x);
        assert_eq!(libm::tanh(x as f64) as f32, x, "{x}");
    }
    // Relative error stays small just above the identity region.
    for x in f32_range(1.0 / 4096.0, 1.0 / 64.0, 101) {
        let rel = ((tanh(x) as f64 - libm::tanh(x as f64)) / libm::tanh(x as f64)).abs();
        assert!(rel < 5e-7, "{x}: {rel:.3e}");
    }
}

/// Every f32 in [0, 10] (1.09e9 values, tens of seconds in release): error bound, relative
/// error below 1, monotonicity. `cargo test --release -p marc-controller --test policy --
/// --ignored tanh_exhaustive`.
#[test]
#[ignore = "exhaustive: every f32 in [0, 10]; run in release"]
fn tanh_exhaustive() {
    let (mut worst, mut at, mut worst_rel, mut prev) = (0.0f64, 0.0f32, 0.0f64, 0.0f32);
    for x in f32_range(0.0, 10.0, 1) {
        let y = tanh(x);
        let t = libm::tanh(x as f64);
        let e = (y as f64 - t).abs();
        if e > worst {
            (worst, at) = (e, x);
        }
        if x > 0.0 && x < 1.0 {
            worst_rel = worst_rel.max(e / t);
        }
        assert!(y >= prev && y <= 1.0, "at {x}");
        prev = y;
    }
    println!("tanh exhaustive: max abs error {worst:.4e} at {at}, max rel error (0 < x < 1) {worst_rel:.3e}");
    assert!(worst <= TANH_MAX_ABS_ERROR as f64);
}

// ---------------------------------------------------------------------------------------------
// Determinism: golden hashes

/// Recompute with `cargo test -p marc-controller --test policy golden -- --nocapture` after an
/// intended change to the numerics (and say why in the commit). Must be the same in debug
/// (opt-level 1), `--release` (opt-level 3, fat LTO) and on the Cortex-M4F.
const GOLDEN_FORWARD: u64 = 0x2869_b201_bf02_6d87;
const GOLDEN_TANH: u64 = 0x10f5_0381_d4cc_e085;

fn forward_digest() -> u64 {
    let mut rng = Rng::new(0x9011_C0DE);
    let mut h = Fnv::new();
    let mut scratch = MlpScratch::<64>::new();
    for _ in 0..8 {
        let p = Params::random(&mut rng, 64, 64, 7);
        let blob = p.blob();
        let net = Mlp::<64, 64, 7>::from_le_bytes(&blob).unwrap();
        for _ in 0..32 {
            let x: [f32; 64] = std::array::from_fn(|_| rng.uniform(-4.0, 4.0) as f32);
            h.f32s(&net.forward(&x, &mut scratch));
            h.f32s(scratch.hidden1());
            h.f32s(scratch.hidden2());
        }
    }
    h.0
}

#[test]
fn golden_forward_hash() {
    let h = forward_digest();
    println!("forward digest {h:#018x}");
    assert_eq!(h, GOLDEN_FORWARD, "forward digest changed: {h:#018x}");
}

#[test]
fn golden_tanh_hash() {
    let mut h = Fnv::new();
    for x in f32_range(0.0, 12.0, 997) {
        h.f32s(&[tanh(x), tanh(-x)]);
    }
    println!("tanh digest {:#018x}", h.0);
    assert_eq!(h.0, GOLDEN_TANH, "tanh digest changed: {:#018x}", h.0);
}
