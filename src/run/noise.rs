//! The random draws both loops make the same way: Gaussian noise and a team's message drops.

use rand::RngExt;

/// A draw of N(0, σ²): σ times a standard normal draw (the same numbers rand_distr's `Normal`
/// gives, without its constructor's error for a σ that validation already checked).
pub fn gaussian(rng: &mut impl rand::Rng, sigma: f64) -> f64 {
    use rand_distr::Distribution;
    let z: f64 = rand_distr::StandardNormal.sample(rng);
    sigma * z
}

/// This step's message drops for a team of `n`: one draw per ordered pair (from · n + to), or
/// with `symmetric_drops` one per pair shared by both directions.
pub fn draw_drops(
    rng: &mut impl rand::Rng,
    n: usize,
    spec: &crate::scenario::Consensus,
) -> Vec<bool> {
    let mut dropped: Vec<bool> = (0..n * n)
        .map(|_| rng.random::<f64>() < spec.drop_probability)
        .collect();
    if spec.symmetric_drops {
        for a in 0..n {
            for b in 0..a {
                dropped[a * n + b] = dropped[b * n + a];
            }
        }
    }
    dropped
}
