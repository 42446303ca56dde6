//! Adam (Kingma & Ba), with the bias corrections, in f32, one parameter vector at a time.

use super::checkpoint::AdamState;

/// Adam's β1.
pub const BETA1: f32 = 0.9;
/// Adam's β2.
pub const BETA2: f32 = 0.999;
/// Adam's ε (the authors' 1e-5).
pub const EPSILON: f32 = 1e-5;

impl AdamState {
    /// A zeroed state for `n` parameters.
    pub fn new(n: usize) -> Self {
        AdamState { m: vec![0.0; n], v: vec![0.0; n], t: 0 }
    }

    /// One step of size `lr` against `grad` on `params`.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f32) {
        self.t += 1;
        let t = self.t as i32;
        let c1 = 1.0 - BETA1.powi(t);
        let c2 = 1.0 - BETA2.powi(t);
        for ((p, g), (m, v)) in params.iter_mut().zip(grad).zip(self.m.iter_mut().zip(self.v.iter_mut())) {
            *m = BETA1 * *m + (1.0 - BETA1) * g;
            *v = BETA2 * *v + (1.0 - BETA2) * g * g;
            let m_hat = *m / c1;
            let v_hat = *v / c2;
            *p -= lr * m_hat / (v_hat.sqrt() + EPSILON);
        }
    }
}

/// Scales `grad` so its 2-norm is at most `max_norm`; returns the norm before.
pub fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad.iter().map(|g| f64::from(*g) * f64::from(*g)).sum::<f64>().sqrt() as f32;
    if norm > max_norm && norm > 0.0 {
        let s = max_norm / norm;
        grad.iter_mut().for_each(|g| *g *= s);
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_moves_each_parameter_by_about_lr_against_its_gradient() {
        let mut s = AdamState::new(3);
        let mut p = [1.0f32, 1.0, 1.0];
        s.step(&mut p, &[0.5, -2.0, 0.0], 0.01);
        // m̂ = g, v̂ = g²: the step is lr·g/(|g| + ε).
        assert!((p[0] - (1.0 - 0.01 * 0.5 / (0.5 + 1e-5))).abs() < 1e-7);
        assert!((p[1] - (1.0 + 0.01 * 2.0 / (2.0 + 1e-5))).abs() < 1e-7);
        assert_eq!(p[2], 1.0);
    }

    #[test]
    fn clipping_caps_the_norm() {
        let mut g = [3.0f32, 4.0];
        assert_eq!(clip_grad_norm(&mut g, 0.5), 5.0);
        assert!((g[0] - 0.3).abs() < 1e-6 && (g[1] - 0.4).abs() < 1e-6);
        let mut small = [0.1f32, 0.0];
        clip_grad_norm(&mut small, 0.5);
        assert_eq!(small, [0.1, 0.0]);
    }
}
