//! Antibody diversity in type `Z_U` and speed `Z_S` (§6.2, eq 13, Table 5).
//!
//! The final antibodies are grouped by antigen; within each group every pair of the sets is
//! compared and scores a point when the attribute differs (ten comparisons for five sets, so
//! at most 10 points). The per-antigen scores are summed and divided by `σ y`, where `σ` is
//! the score expected from random sets, so that a random selection scores 1.

/// `σ` for the type `U` (Table 5's expected total; exactly 10 · 5/6 for six types).
pub const SIGMA_U: f64 = 8.333;
/// `σ` for the speed `S` (751 possible speeds: 10 · 750/751 ≈ 10).
pub const SIGMA_S: f64 = 10.000;

/// The number of pairwise comparisons with different values (§6.2): for
/// `[1, 3, 4, 4, 1]` two of the ten pairs are equal, so 8 points.
pub fn pairwise_points<T: PartialEq>(values: &[T]) -> u32 {
    let mut points = 0;
    for (i, a) in values.iter().enumerate() {
        for b in &values[i + 1..] {
            if a != b {
                points += 1;
            }
        }
    }
    points
}

/// Eq 13: `Z = Σ_j z_j / (σ y)`, where `sets[i][j]` is the attribute of set `i`'s antibody for
/// antigen `j` and `z_j` the pairwise points of column `j`. `y` is the number of antigens
/// (the shortest set's length). Returns 0 for no antigens.
pub fn diversity<T: PartialEq>(sets: &[Vec<T>], sigma: f64) -> f64 {
    let y = sets.iter().map(Vec::len).min().unwrap_or(0);
    if y == 0 {
        return 0.0;
    }
    let total: u32 = (0..y)
        .map(|j| {
            let column: Vec<&T> = sets.iter().map(|s| &s[j]).collect();
            pairwise_points(&column)
        })
        .sum();
    f64::from(total) / (sigma * y as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_example_scores_eight() {
        assert_eq!(pairwise_points(&[1, 3, 4, 4, 1]), 8);
        assert_eq!(pairwise_points(&[0, 1, 2, 3, 4]), 10);
        assert_eq!(pairwise_points(&[2, 2, 2, 2, 2]), 0);
        assert_eq!(pairwise_points(&[5, 5, 5, 5, 1]), 4);
        assert_eq!(pairwise_points(&[5, 5, 5, 1, 1]), 6);
    }

    /// Table 5 is the distribution of the points over all 6^5 equally likely type vectors:
    /// reproduce each row's frequency (%) and expected score, and the total 8.333.
    #[test]
    fn table5_reproduced() {
        let mut count_by_points = [0u32; 11];
        for code in 0..6u32.pow(5) {
            let mut v = [0u32; 5];
            let mut c = code;
            for x in &mut v {
                *x = c % 6;
                c /= 6;
            }
            count_by_points[pairwise_points(&v) as usize] += 1;
        }
        let n = f64::from(6u32.pow(5));
        // (points, frequency %, expected score) from Table 5.
        let table5 = [
            (10, 9.26, 0.926),
            (9, 46.30, 4.167),
            (8, 23.15, 1.852),
            (7, 15.43, 1.080),
            (6, 3.86, 0.231),
            (4, 1.93, 0.077),
            (0, 0.08, 0.000),
        ];
        let mut total_freq = 0.0;
        let mut total_score = 0.0;
        for (points, freq, score) in table5 {
            let f = 100.0 * f64::from(count_by_points[points]) / n;
            let s = f64::from(points as u32) * f / 100.0;
            assert!(
                (f - freq).abs() < 0.005,
                "{points} points: {f:.3} % vs {freq}"
            );
            assert!(
                (s - score).abs() < 0.0005,
                "{points} points: {s:.4} vs {score}"
            );
            total_freq += f;
            total_score += s;
        }
        assert!((total_freq - 100.0).abs() < 1e-9, "all outcomes covered");
        assert!((total_score - SIGMA_U).abs() < 0.0005, "{total_score}");
        // Speed: 751 values, P(pair differs) = 750/751 → σ_S ≈ 10.
        assert!((10.0 * 750.0 / 751.0 - SIGMA_S).abs() < 0.02);
    }

    #[test]
    fn eq13() {
        // Two antigens, five sets: column 0 = [1 3 4 4 1] (8), column 1 all equal (0).
        let sets: Vec<Vec<u8>> = [[1, 0], [3, 0], [4, 0], [4, 0], [1, 0]]
            .iter()
            .map(|r| r.to_vec())
            .collect();
        let z = diversity(&sets, SIGMA_U);
        assert!((z - 8.0 / (8.333 * 2.0)).abs() < 1e-12);
        // All different everywhere: 10 / σ.
        let sets: Vec<Vec<u16>> = (0..5).map(|i| vec![100 + i; 8]).collect();
        assert!((diversity(&sets, SIGMA_S) - 1.0).abs() < 1e-12);
        assert_eq!(diversity::<u8>(&[], SIGMA_U), 0.0);
    }
}
