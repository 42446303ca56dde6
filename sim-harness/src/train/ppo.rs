//! The pieces of PPO: generalised advantage estimation and the per-sample losses with their
//! gradients (closed form: the actor outputs a Gaussian's mean, the log-std is a free vector).

/// ln(2π).
const LN_2PI: f32 = 1.837_877_1;

/// GAE over one environment's trajectory (paper Eq. 3-5): `rewards[t]`, `values[t]`,
/// `terminal[t]` (the episode ended after step t), `last_value` (the value of the state after
/// the last step). Returns (advantages, returns = advantages + values).
pub fn gae(
    rewards: &[f32],
    values: &[f32],
    terminal: &[bool],
    last_value: f32,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = rewards.len();
    let mut adv = vec![0.0f32; n];
    let mut next_value = last_value;
    let mut running = 0.0f32;
    for t in (0..n).rev() {
        let mask = if terminal[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * next_value * mask - values[t];
        running = delta + gamma * lambda * mask * running;
        adv[t] = running;
        next_value = values[t];
    }
    let ret = adv.iter().zip(values).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// Log-density of `u` under a diagonal Gaussian (`mean`, `log_std`).
pub fn log_prob(u: &[f32], mean: &[f32], log_std: &[f32]) -> f32 {
    let mut lp = 0.0f32;
    for ((&x, &m), &ls) in u.iter().zip(mean).zip(log_std) {
        let z = (x - m) / ls.exp();
        lp += -0.5 * z * z - ls - 0.5 * LN_2PI;
    }
    lp
}

/// Entropy of a diagonal Gaussian with `log_std`.
pub fn entropy(log_std: &[f32]) -> f32 {
    log_std.iter().map(|ls| ls + 0.5 * (1.0 + LN_2PI)).sum()
}

/// One sample's clipped-surrogate term and its gradients.
#[derive(Clone, Debug, PartialEq)]
pub struct SurrogateGrad {
    /// The sample's policy loss `−min(r A, clip(r, 1 ± ε) A)`.
    pub loss: f32,
    /// ∂loss/∂mean.
    pub d_mean: Vec<f32>,
    /// ∂loss/∂log_std.
    pub d_log_std: Vec<f32>,
    /// The probability ratio r.
    pub ratio: f32,
    /// Whether the clip was active (the gradient is zero).
    pub clipped: bool,
}

/// The clipped surrogate of one sample: action `u` (pre-squash), old log-probability, its
/// advantage, the current mean and log-std, the clip ε.
pub fn surrogate(
    u: &[f32],
    old_log_prob: f32,
    advantage: f32,
    mean: &[f32],
    log_std: &[f32],
    clip: f32,
) -> SurrogateGrad {
    let k = u.len();
    let mut d_mean = vec![0.0f32; k];
    let mut d_log_std = vec![0.0f32; k];
    let (loss, ratio, clipped) =
        surrogate_into(u, old_log_prob, advantage, mean, log_std, clip, &mut d_mean, &mut d_log_std);
    SurrogateGrad { loss, d_mean, d_log_std, ratio, clipped }
}

/// [`surrogate`] without allocating (the trainer's per-sample loop): writes ∂loss/∂mean and
/// ∂loss/∂log_std into `d_mean` and `d_log_std` (`u.len()` each; zeros where the clip is
/// active) and returns the loss, the ratio and whether the clip was active.
#[allow(clippy::too_many_arguments)]
pub fn surrogate_into(
    u: &[f32],
    old_log_prob: f32,
    advantage: f32,
    mean: &[f32],
    log_std: &[f32],
    clip: f32,
    d_mean: &mut [f32],
    d_log_std: &mut [f32],
) -> (f32, f32, bool) {
    let lp = log_prob(u, mean, log_std);
    let ratio = (lp - old_log_prob).exp();
    let unclipped = ratio * advantage;
    let clipped_ratio = ratio.clamp(1.0 - clip, 1.0 + clip);
    let clipped_obj = clipped_ratio * advantage;
    let (objective, clipped) = if clipped_obj < unclipped { (clipped_obj, true) } else { (unclipped, false) };
    if clipped {
        d_mean.iter_mut().for_each(|g| *g = 0.0);
        d_log_std.iter_mut().for_each(|g| *g = 0.0);
    } else {
        // ∂(r A)/∂θ = r A ∂lp/∂θ; the loss is its negative.
        let g = -ratio * advantage;
        for ((((dm, dl), &uj), &mj), &ls) in
            d_mean.iter_mut().zip(d_log_std.iter_mut()).zip(u).zip(mean).zip(log_std)
        {
            let sigma = ls.exp();
            let z = (uj - mj) / sigma;
            *dm = g * z / sigma;
            *dl = g * (z * z - 1.0);
        }
    }
    (-objective, ratio, clipped)
}

/// Mean and standard deviation normalisation of advantages (σ floored at 1e-8).
pub fn normalise(values: &mut [f32]) {
    if values.is_empty() {
        return;
    }
    let n = values.len() as f64;
    let mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = values.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n;
    let std = var.sqrt().max(1e-8);
    values.iter_mut().for_each(|v| *v = ((f64::from(*v) - mean) / std) as f32);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32) {
        assert!((a - b).abs() < 1e-5, "{a} != {b}");
    }

    #[test]
    fn gae_by_hand() {
        // γ 0.9, λ 0.5; rewards 1, 2, 3; values 0.5, 1, 1.5; last value 2; no terminal.
        let (adv, ret) = gae(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5], &[false; 3], 2.0, 0.9, 0.5);
        // δ2 = 3 + 0.9·2 − 1.5 = 3.3; δ1 = 2 + 0.9·1.5 − 1 = 2.35; δ0 = 1 + 0.9·1 − 0.5 = 1.4
        // A2 = 3.3; A1 = 2.35 + 0.45·3.3 = 3.835; A0 = 1.4 + 0.45·3.835 = 3.12575
        close(adv[2], 3.3);
        close(adv[1], 3.835);
        close(adv[0], 3.12575);
        close(ret[0], 3.62575);
        // A terminal after step 1 cuts the bootstrap and the recursion there.
        let (adv, _) = gae(&[1.0, 2.0, 3.0], &[0.5, 1.0, 1.5], &[false, true, false], 2.0, 0.9, 0.5);
        close(adv[1], 1.0); // δ1 = 2 − 1
        close(adv[0], 1.4 + 0.45 * 1.0);
    }

    #[test]
    fn log_prob_and_entropy_by_hand() {
        // N(0, 1) at 0: −½ ln 2π; N(1, e) at 1 + e: −½ − 1 − ½ ln 2π.
        close(log_prob(&[0.0], &[0.0], &[0.0]), -0.918_938_5);
        close(log_prob(&[1.0 + std::f32::consts::E], &[1.0], &[1.0]), -0.5 - 1.0 - 0.918_938_5);
        close(entropy(&[0.0, 1.0]), 1.418_938_5 + 2.418_938_5);
    }

    #[test]
    fn surrogate_clips_and_its_gradient_matches_finite_differences() {
        let u = [0.3f32, -0.2];
        let mean = [0.1f32, 0.0];
        let log_std = [-0.5f32, -0.3];
        let old = log_prob(&u, &mean, &log_std) - 0.05;
        let s = surrogate(&u, old, 1.5, &mean, &log_std, 0.2);
        close(s.ratio, 0.05f32.exp());
        assert!(!s.clipped);
        close(s.loss, -s.ratio * 1.5);
        let eps = 1e-3f32;
        for j in 0..2 {
            let mut mp = mean;
            let mut mm = mean;
            mp[j] += eps;
            mm[j] -= eps;
            let fd = (surrogate(&u, old, 1.5, &mp, &log_std, 0.2).loss
                - surrogate(&u, old, 1.5, &mm, &log_std, 0.2).loss)
                / (2.0 * eps);
            assert!((fd - s.d_mean[j]).abs() < 1e-2, "mean {j}: {fd} vs {}", s.d_mean[j]);
            let mut lp = log_std;
            let mut lm = log_std;
            lp[j] += eps;
            lm[j] -= eps;
            let fd = (surrogate(&u, old, 1.5, &mean, &lp, 0.2).loss
                - surrogate(&u, old, 1.5, &mean, &lm, 0.2).loss)
                / (2.0 * eps);
            assert!((fd - s.d_log_std[j]).abs() < 1e-2, "log std {j}: {fd} vs {}", s.d_log_std[j]);
        }
        // Ratio well above 1 + ε with a positive advantage: clipped, no gradient.
        let s = surrogate(&u, old - 1.0, 1.5, &mean, &log_std, 0.2);
        assert!(s.clipped);
        close(s.loss, -1.2 * 1.5);
        assert!(s.d_mean.iter().all(|&g| g == 0.0));
        // Negative advantage and a ratio below 1 − ε: clipped too.
        let s = surrogate(&u, old + 1.0, -1.0, &mean, &log_std, 0.2);
        assert!(s.clipped);
        close(s.loss, 0.8);
    }

    #[test]
    fn normalised_advantages_have_zero_mean_unit_std() {
        let mut v = [1.0f32, 2.0, 3.0, 6.0];
        normalise(&mut v);
        let mean: f32 = v.iter().sum::<f32>() / 4.0;
        let var: f32 = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / 4.0;
        close(mean, 0.0);
        close(var, 1.0);
    }
}
