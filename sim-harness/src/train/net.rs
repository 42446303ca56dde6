//! The networks the trainer optimises: `IN → H → H → OUT` MLPs with two tanh layers, in the
//! controller's parameter layout (`marc_controller::policy::mlp`), forward and backward over a
//! batch with a fixed loop order.
//!
//! The forward pass uses the controller's own [`dot()`] (eight partial sums in a fixed order) and
//! [`tanh()`], so the mean action the trainer computes for an observation is the one the firmware
//! computes from the exported bundle, bit for bit. The backward pass uses `1 − tanh²` of those
//! activations.

use marc_controller::policy::{dot, tanh};

use crate::rng::Rng;

/// The sizes of an MLP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MlpShape {
    /// Inputs.
    pub input: usize,
    /// Hidden width (both layers).
    pub hidden: usize,
    /// Outputs.
    pub output: usize,
}

/// Offsets of the six tensors in the parameter vector.
#[derive(Clone, Copy, Debug)]
struct Offsets {
    w1: usize,
    b1: usize,
    w2: usize,
    b2: usize,
    w3: usize,
    b3: usize,
    end: usize,
}

impl MlpShape {
    fn offsets(&self) -> Offsets {
        let (i, h, o) = (self.input, self.hidden, self.output);
        let w1 = 0;
        let b1 = w1 + h * i;
        let w2 = b1 + h;
        let b2 = w2 + h * h;
        let w3 = b2 + h;
        let b3 = w3 + o * h;
        Offsets { w1, b1, w2, b2, w3, b3, end: b3 + o }
    }

    /// Number of parameters.
    pub fn param_count(&self) -> usize {
        self.offsets().end
    }

    /// Orthogonally initialised parameters (rows of each weight matrix orthonormal, scaled by
    /// `gain`: √2 for the hidden layers, `out_gain` for the last), zero biases.
    pub fn init(&self, rng: &mut Rng, out_gain: f64) -> Vec<f32> {
        let o = self.offsets();
        let mut p = vec![0.0f32; o.end];
        let sqrt2 = std::f64::consts::SQRT_2;
        orthogonal(&mut p[o.w1..o.b1], self.hidden, self.input, sqrt2, rng);
        orthogonal(&mut p[o.w2..o.b2], self.hidden, self.hidden, sqrt2, rng);
        orthogonal(&mut p[o.w3..o.b3], self.output, self.hidden, out_gain, rng);
        p
    }
}

/// Fills `w` (`rows × cols`, row-major) with a `gain`-scaled matrix whose rows (if `rows ≤
/// cols`) or columns are orthonormal: Gram-Schmidt on Gaussian vectors, in f64, in a fixed
/// order.
fn orthogonal(w: &mut [f32], rows: usize, cols: usize, gain: f64, rng: &mut Rng) {
    let (n, len) = if rows <= cols { (rows, cols) } else { (cols, rows) };
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(n);
    while basis.len() < n {
        let mut v: Vec<f64> = (0..len).map(|_| rng.normal()).collect();
        for b in &basis {
            let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm > 1e-6 {
            v.iter_mut().for_each(|x| *x /= norm);
            basis.push(v);
        }
    }
    for r in 0..rows {
        for c in 0..cols {
            let value = if rows <= cols { basis[r][c] } else { basis[c][r] };
            w[r * cols + c] = (gain * value) as f32;
        }
    }
}

/// Activations of a batch, kept for the backward pass.
#[derive(Clone, Debug, Default)]
pub struct Activations {
    /// Batch size.
    pub n: usize,
    x: Vec<f32>,
    h1: Vec<f32>,
    h2: Vec<f32>,
    /// Outputs `[n][OUT]`.
    pub out: Vec<f32>,
}

/// One sample's forward pass (the controller's computation): `x` `[IN]` → `out` `[OUT]`.
pub fn forward_one(shape: &MlpShape, p: &[f32], x: &[f32], h1: &mut [f32], h2: &mut [f32], out: &mut [f32]) {
    let o = shape.offsets();
    let (i, h, k) = (shape.input, shape.hidden, shape.output);
    for j in 0..h {
        h1[j] = tanh(dot(&p[o.w1 + j * i..o.w1 + (j + 1) * i], x) + p[o.b1 + j]);
    }
    for j in 0..h {
        h2[j] = tanh(dot(&p[o.w2 + j * h..o.w2 + (j + 1) * h], h1) + p[o.b2 + j]);
    }
    for m in 0..k {
        out[m] = dot(&p[o.w3 + m * h..o.w3 + (m + 1) * h], h2) + p[o.b3 + m];
    }
}

/// The forward pass of `n` samples `x` `[n][IN]`, keeping what backward needs.
pub fn forward(shape: &MlpShape, p: &[f32], x: &[f32], n: usize, acts: &mut Activations) {
    let (i, h, k) = (shape.input, shape.hidden, shape.output);
    acts.n = n;
    acts.x.clear();
    acts.x.extend_from_slice(&x[..n * i]);
    acts.h1.resize(n * h, 0.0);
    acts.h2.resize(n * h, 0.0);
    acts.out.resize(n * k, 0.0);
    for s in 0..n {
        let (h1, h2, out) = (
            &mut acts.h1[s * h..(s + 1) * h],
            &mut acts.h2[s * h..(s + 1) * h],
            &mut acts.out[s * k..(s + 1) * k],
        );
        forward_one(shape, p, &x[s * i..(s + 1) * i], h1, h2, out);
    }
}

/// Adds the gradient of `Σ_s d_out[s] · out[s]` with respect to the parameters to `grad`
/// (samples in order, then units in order: a fixed summation order).
///
/// The inner loops run over zipped row slices rather than indices: the same operations on each
/// element in the same order (so the same bits), without a bounds check per element, which
/// lets the compiler vectorise them (element-wise, so lanes never mix sums).
pub fn backward(shape: &MlpShape, p: &[f32], acts: &Activations, d_out: &[f32], grad: &mut [f32]) {
    let o = shape.offsets();
    let (i, h, k) = (shape.input, shape.hidden, shape.output);
    let mut d2 = vec![0.0f32; h];
    let mut d1 = vec![0.0f32; h];
    let (g_w1, rest) = grad[o.w1..o.end].split_at_mut(o.b1 - o.w1);
    let (g_b1, rest) = rest.split_at_mut(o.w2 - o.b1);
    let (g_w2, rest) = rest.split_at_mut(o.b2 - o.w2);
    let (g_b2, rest) = rest.split_at_mut(o.w3 - o.b2);
    let (g_w3, g_b3) = rest.split_at_mut(o.b3 - o.w3);
    let (p_w2, p_w3) = (&p[o.w2..o.b2], &p[o.w3..o.b3]);
    for s in 0..acts.n {
        let x = &acts.x[s * i..(s + 1) * i];
        let h1 = &acts.h1[s * h..(s + 1) * h];
        let h2 = &acts.h2[s * h..(s + 1) * h];
        let g = &d_out[s * k..(s + 1) * k];
        d2.iter_mut().for_each(|v| *v = 0.0);
        for (((&gm, gb), g_row), p_row) in g
            .iter()
            .zip(g_b3.iter_mut())
            .zip(g_w3.chunks_exact_mut(h.max(1)))
            .zip(p_w3.chunks_exact(h.max(1)))
        {
            if gm == 0.0 {
                continue;
            }
            *gb += gm;
            for (((gw, &hj), dj), &pw) in g_row.iter_mut().zip(h2).zip(d2.iter_mut()).zip(p_row) {
                *gw += gm * hj;
                *dj += pw * gm;
            }
        }
        for (dj, &hj) in d2.iter_mut().zip(h2) {
            *dj *= 1.0 - hj * hj;
        }
        d1.iter_mut().for_each(|v| *v = 0.0);
        for (((&gj, gb), g_row), p_row) in d2
            .iter()
            .zip(g_b2.iter_mut())
            .zip(g_w2.chunks_exact_mut(h.max(1)))
            .zip(p_w2.chunks_exact(h.max(1)))
        {
            *gb += gj;
            for (((gw, &hc), dc), &pw) in g_row.iter_mut().zip(h1).zip(d1.iter_mut()).zip(p_row) {
                *gw += gj * hc;
                *dc += pw * gj;
            }
        }
        for (((&dj, &hj), gb), g_row) in
            d1.iter().zip(h1).zip(g_b1.iter_mut()).zip(g_w1.chunks_exact_mut(i.max(1)))
        {
            let gj = dj * (1.0 - hj * hj);
            *gb += gj;
            for (gw, &xc) in g_row.iter_mut().zip(x) {
                *gw += gj * xc;
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The backward pass as first written, with indexed loops: [`backward`] must give its bits.
    pub(crate) fn backward_by_index(
        shape: &MlpShape,
        p: &[f32],
        acts: &Activations,
        d_out: &[f32],
        grad: &mut [f32],
    ) {
        let o = shape.offsets();
        let (i, h, k) = (shape.input, shape.hidden, shape.output);
        let mut d2 = vec![0.0f32; h];
        let mut d1 = vec![0.0f32; h];
        for s in 0..acts.n {
            let x = &acts.x[s * i..(s + 1) * i];
            let h1 = &acts.h1[s * h..(s + 1) * h];
            let h2 = &acts.h2[s * h..(s + 1) * h];
            let g = &d_out[s * k..(s + 1) * k];
            d2.iter_mut().for_each(|v| *v = 0.0);
            for m in 0..k {
                let gm = g[m];
                if gm == 0.0 {
                    continue;
                }
                grad[o.b3 + m] += gm;
                let row = o.w3 + m * h;
                for j in 0..h {
                    grad[row + j] += gm * h2[j];
                    d2[j] += p[row + j] * gm;
                }
            }
            for j in 0..h {
                d2[j] *= 1.0 - h2[j] * h2[j];
            }
            d1.iter_mut().for_each(|v| *v = 0.0);
            for j in 0..h {
                let gj = d2[j];
                grad[o.b2 + j] += gj;
                let row = o.w2 + j * h;
                for c in 0..h {
                    grad[row + c] += gj * h1[c];
                    d1[c] += p[row + c] * gj;
                }
            }
            for j in 0..h {
                let gj = d1[j] * (1.0 - h1[j] * h1[j]);
                grad[o.b1 + j] += gj;
                let row = o.w1 + j * i;
                for c in 0..i {
                    grad[row + c] += gj * x[c];
                }
            }
        }
    }

    /// The sliced backward pass adds exactly what the indexed one adds, on top of a non-zero
    /// gradient, with some output gradients zero (the skipped rows) and odd sizes.
    #[test]
    fn backward_equals_the_indexed_loops_bit_for_bit() {
        for (input, hidden, output) in [(64, 64, 7), (5, 3, 1), (9, 13, 8)] {
            let shape = MlpShape { input, hidden, output };
            let mut rng = Rng::new(21);
            let p: Vec<f32> =
                shape.init(&mut rng, 0.5).iter().map(|v| v + (0.05 * rng.normal()) as f32).collect();
            let n = 37;
            let x: Vec<f32> = (0..n * input).map(|_| rng.normal() as f32).collect();
            let d_out: Vec<f32> =
                (0..n * output).map(|k| if k % 5 == 2 { 0.0 } else { rng.normal() as f32 }).collect();
            let mut acts = Activations::default();
            forward(&shape, &p, &x, n, &mut acts);
            let start: Vec<f32> = (0..shape.param_count()).map(|_| rng.normal() as f32).collect();
            let (mut a, mut b) = (start.clone(), start);
            backward(&shape, &p, &acts, &d_out, &mut a);
            backward_by_index(&shape, &p, &acts, &d_out, &mut b);
            let bits = |v: &[f32]| v.iter().map(|g| g.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "{input}-{hidden}-{output}");
        }
    }

    /// Central finite differences in f64 of `loss(p) = Σ w·out` against the analytic gradient.
    #[test]
    fn gradient_matches_finite_differences() {
        let shape = MlpShape { input: 5, hidden: 6, output: 3 };
        let mut rng = Rng::new(11);
        let p = shape.init(&mut rng, 1.0);
        // Non-zero biases too.
        let p: Vec<f32> = p.iter().map(|v| v + (0.1 * rng.normal()) as f32).collect();
        let n = 4;
        let x: Vec<f32> = (0..n * shape.input).map(|_| rng.normal() as f32).collect();
        let w: Vec<f32> = (0..n * shape.output).map(|_| rng.normal() as f32).collect();
        let loss = |q: &[f32]| -> f64 {
            let mut a = Activations::default();
            forward(&shape, q, &x, n, &mut a);
            a.out.iter().zip(&w).map(|(o, w)| f64::from(*o) * f64::from(*w)).sum()
        };
        let mut acts = Activations::default();
        forward(&shape, &p, &x, n, &mut acts);
        let mut grad = vec![0.0f32; shape.param_count()];
        backward(&shape, &p, &acts, &w, &mut grad);
        let eps = 1e-2f32;
        let mut worst = 0.0f64;
        for k in 0..p.len() {
            let mut plus = p.clone();
            let mut minus = p.clone();
            plus[k] += eps;
            minus[k] -= eps;
            let fd = (loss(&plus) - loss(&minus)) / (2.0 * f64::from(eps));
            let err = (fd - f64::from(grad[k])).abs() / (1.0 + fd.abs());
            worst = worst.max(err);
        }
        assert!(worst < 2e-3, "worst relative gradient error {worst}");
    }

    #[test]
    fn orthogonal_rows_are_orthonormal_times_gain() {
        let mut rng = Rng::new(3);
        let mut w = vec![0.0f32; 4 * 6];
        orthogonal(&mut w, 4, 6, 2.0, &mut rng);
        for a in 0..4 {
            for b in 0..4 {
                let d: f32 = (0..6).map(|c| w[a * 6 + c] * w[b * 6 + c]).sum();
                let expect = if a == b { 4.0 } else { 0.0 };
                assert!((d - expect).abs() < 1e-4, "{a},{b}: {d}");
            }
        }
    }

    #[test]
    fn batch_forward_equals_one_sample_forward() {
        let shape = MlpShape { input: 64, hidden: 64, output: 7 };
        let mut rng = Rng::new(5);
        let p = shape.init(&mut rng, 0.01);
        let x: Vec<f32> = (0..3 * 64).map(|_| rng.normal() as f32).collect();
        let mut acts = Activations::default();
        forward(&shape, &p, &x, 3, &mut acts);
        let (mut h1, mut h2, mut out) = (vec![0.0; 64], vec![0.0; 64], vec![0.0; 7]);
        forward_one(&shape, &p, &x[64..128], &mut h1, &mut h2, &mut out);
        assert_eq!(&acts.out[7..14], &out[..]);
    }
}
