//! Roulette-wheel selection of two distinct parents per child (§4.3).

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use super::error::GaError;

/// Spin a roulette wheel whose slot widths are `weights` (non-negative, positive sum) and
/// return the index of the slot hit. Slots listed in `exclude` have width zero.
fn spin(weights: &[f64], exclude: Option<usize>, rng: &mut ChaCha8Rng) -> usize {
    let total: f64 = weights
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != exclude)
        .map(|(_, w)| *w)
        .sum();
    let mut target = rng.random::<f64>() * total;
    let mut last = 0;
    for (i, &w) in weights.iter().enumerate() {
        if Some(i) == exclude || w <= 0.0 {
            continue;
        }
        last = i;
        if target < w {
            return i;
        }
        target -= w;
    }
    // Rounding left a sliver past the last slot: it belongs to the last non-empty slot.
    last
}

/// Choose two **distinct** parents by roulette wheel with slot widths proportional to the
/// relative fitness `mu` (eq 1). The first parent is hit with probability `μ_a`; the second
/// is spun on the wheel without the first, so the ordered pair `(a, b)` has probability
/// `μ_a μ_b / (1 − μ_a)` — the same as re-spinning until the two differ.
///
/// Needs at least two individuals with positive relative fitness.
pub fn roulette_pair(mu: &[f64], rng: &mut ChaCha8Rng) -> Result<(usize, usize), GaError> {
    let positive = mu.iter().filter(|m| m.is_finite() && **m > 0.0).count();
    if positive < 2 {
        return Err(GaError::PopulationTooSmall(positive));
    }
    let a = spin(mu, None, rng);
    let b = spin(mu, Some(a), rng);
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::ga::fitness::relative_fitness;

    #[test]
    fn parents_are_distinct_and_proportional() {
        // Absolute fitness → relative fitness (eq 1).
        let f = [250.0, 400.0, 800.0, 1600.0, 2250.0];
        let mu = relative_fitness(&f).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let mut first = [0u32; 5];
        let mut pair = [[0u32; 5]; 5];
        for _ in 0..n {
            let (a, b) = roulette_pair(&mu, &mut rng).unwrap();
            assert_ne!(a, b);
            first[a] += 1;
            pair[a][b] += 1;
        }
        // The first parent's frequency is μ_a; allow 4.5 binomial standard deviations.
        for a in 0..5 {
            let p = mu[a];
            let sd = (n as f64 * p * (1.0 - p)).sqrt();
            let dev = (f64::from(first[a]) - n as f64 * p).abs();
            assert!(
                dev < 4.5 * sd,
                "parent {a}: {} vs {}",
                first[a],
                n as f64 * p
            );
        }
        // Ordered pairs: μ_a μ_b / (1 − μ_a); a chi-square over the 20 cells
        // (19 degrees of freedom; 43.8 is the 0.999 quantile).
        let mut chi2 = 0.0;
        for a in 0..5 {
            for b in 0..5 {
                if a == b {
                    assert_eq!(pair[a][b], 0);
                    continue;
                }
                let e = n as f64 * mu[a] * mu[b] / (1.0 - mu[a]);
                chi2 += (f64::from(pair[a][b]) - e).powi(2) / e;
            }
        }
        assert!(chi2 < 43.8, "chi2 = {chi2}");
        // The fittest (lowest f) is picked most often.
        assert!(first[0] > first[1] && first[1] > first[2] && first[2] > first[3]);
    }

    #[test]
    fn needs_two_candidates() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        assert!(matches!(
            roulette_pair(&[1.0], &mut rng),
            Err(GaError::PopulationTooSmall(1))
        ));
        assert!(roulette_pair(&[0.5, 0.5], &mut rng).is_ok());
    }
}
