//! The statistics every layer uses, in one place so that a table, a figure and a test compute
//! them the same way, to the bit: means over realisations and standard errors, and what a study
//! concludes from its per-road J as pure functions (the gain and its paired standard error, the
//! bootstrap interval of an optimum, whether a schedule is resolved). No evaluation happens here.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;

/// Arithmetic mean, summed in order; NaN for no values.
pub fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Unbiased sample variance about `mean`; 0 for fewer than two values.
pub fn sample_variance(xs: &[f64], mean: f64) -> f64 {
    if xs.len() < 2 {
        return 0.0;
    }
    xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0)
}

/// Standard error of the mean, sqrt(s² / n); 0 for fewer than two values.
pub fn standard_error(xs: &[f64]) -> f64 {
    (sample_variance(xs, mean(xs)) / xs.len() as f64).sqrt()
}

/// (J_classic - J_opt) / J_classic, %.
pub fn improvement_pct(j_classic: f64, j_opt: f64) -> f64 {
    (j_classic - j_opt) / j_classic * 100.0
}

/// The standard error (%) of the gain (J_base - J_other) / J_base from the per-road J (N) of
/// two designs on the same roads: the standard error of the mean difference over the mean of
/// J_base. None with one road, roads that do not pair up, or a failed road (None).
pub fn paired_gain_stderr_j(base: &[Option<f64>], other: &[Option<f64>]) -> Option<f64> {
    if base.len() < 2 || base.len() != other.len() {
        return None;
    }
    let base: Vec<f64> = base.iter().copied().collect::<Option<_>>()?;
    let other: Vec<f64> = other.iter().copied().collect::<Option<_>>()?;
    let d: Vec<f64> = base.iter().zip(&other).map(|(b, o)| b - o).collect();
    Some(standard_error(&d) / mean(&base) * 100.0)
}

/// Per speed, whether the interval of the optimum is narrower than the smallest change of the
/// optimum to a neighbouring speed; None without an interval or a neighbour.
pub fn resolved(optima: &[f64], intervals: &[Option<[f64; 2]>]) -> Vec<Option<bool>> {
    (0..optima.len())
        .map(|i| {
            let change = [i.checked_sub(1), Some(i + 1).filter(|&j| j < optima.len())]
                .into_iter()
                .flatten()
                .map(|j| (optima[j] - optima[i]).abs())
                .reduce(f64::min)?;
            intervals[i].map(|ci| ci[1] - ci[0] < change)
        })
        .collect()
}

/// Whether the interval `ci` lies within ±`pct` % of `value`.
pub fn within(ci: [f64; 2], value: f64, pct: f64) -> bool {
    let half = pct / 100.0 * value.abs();
    value - ci[0] <= half && ci[1] - value <= half
}

/// `n` values from `low` to `high`, evenly spaced in log.
pub fn log_scan(low: f64, high: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| low * (high / low).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// Optimal k_s of a J curve sampled at `ks` (log-spaced): the best sample, refined by the
/// vertex of the parabola in log k_s through it and its neighbours where all three are finite
/// (a neighbour a road failed at is +inf, and its parabola NaN).
pub fn curve_minimum(ks: &[f64], j: &[f64]) -> f64 {
    let i = (0..j.len())
        .min_by(|&a, &b| j[a].total_cmp(&j[b]))
        .expect("non-empty scan");
    if i == 0 || i + 1 == j.len() || !j[i - 1..=i + 1].iter().all(|y| y.is_finite()) {
        return ks[i];
    }
    let (x0, x1, x2) = (ks[i - 1].ln(), ks[i].ln(), ks[i + 1].ln());
    let (y0, y1, y2) = (j[i - 1], j[i], j[i + 1]);
    let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    if a <= 0.0 {
        return ks[i];
    }
    (-b / (2.0 * a)).clamp(x0, x2).exp()
}

/// The bootstrap's answer at one speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Optimum of the scan of the mean over every road, N/m (a check on the optimiser).
    pub scan: f64,
    /// 95 % bootstrap interval of the optimal k_s, N/m.
    pub ci: [f64; 2],
}

/// The scan optimum of the mean and the 95 % bootstrap interval of the optimal k_s at one
/// speed, from `j[k][r]` (J of scan stiffness `ks[k]` on road r; +inf where the road failed):
/// each of `resamples` resamples of the roads is re-optimised on the same scan, so resampling
/// costs no integration. None with fewer than two roads (one road has no spread to resample)
/// or no resamples.
pub fn bootstrap(
    ks: &[f64],
    j: &[Vec<f64>],
    resamples: usize,
    rng: &mut ChaCha8Rng,
) -> Option<Interval> {
    let (scan, optima) = resampled_optima(j, resamples, rng, |curve| [curve_minimum(ks, curve)])?;
    Some(Interval {
        scan: scan[0],
        ci: percentile_interval(optima.iter().map(|o| o[0]).collect()),
    })
}

/// The bootstrap's answer at one speed over a grid of two stiffnesses (the half car's k_f and
/// k_r): per gene, as [`Interval`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridInterval {
    /// Optimum of the scan of the mean over every road, N/m, per gene.
    pub scan: [f64; 2],
    /// 95 % bootstrap interval of each gene's optimum, N/m.
    pub ci: [[f64; 2]; 2],
}

/// [`bootstrap`] over the grid `xs` × `ys` (log-spaced): `j[i * ys.len() + k][r]` is J at
/// (`xs[i]`, `ys[k]`) on road r. Each resample's optimum is the grid's best point, refined
/// along each axis by [`curve_minimum`] through it; the interval is each gene's percentiles.
pub fn bootstrap_grid(
    xs: &[f64],
    ys: &[f64],
    j: &[Vec<f64>],
    resamples: usize,
    rng: &mut ChaCha8Rng,
) -> Option<GridInterval> {
    let (scan, optima) =
        resampled_optima(j, resamples, rng, |surface| grid_minimum(xs, ys, surface))?;
    Some(GridInterval {
        scan,
        ci: std::array::from_fn(|g| percentile_interval(optima.iter().map(|o| o[g]).collect())),
    })
}

/// The optimum of a surface sampled on `xs` × `ys` (`z[i * ys.len() + k]`): the best sample,
/// each coordinate refined by [`curve_minimum`] along its axis through it.
pub fn grid_minimum(xs: &[f64], ys: &[f64], z: &[f64]) -> [f64; 2] {
    let best = (0..z.len())
        .min_by(|&a, &b| z[a].total_cmp(&z[b]))
        .expect("non-empty scan");
    let (i, k) = (best / ys.len(), best % ys.len());
    let row: Vec<f64> = (0..xs.len()).map(|a| z[a * ys.len() + k]).collect();
    [
        curve_minimum(xs, &row),
        curve_minimum(ys, &z[i * ys.len()..(i + 1) * ys.len()]),
    ]
}

/// `optimum` of the mean of `j[point][road]` over every road, and over each of `resamples`
/// resamples of the roads (with replacement, drawn from `rng`); None with fewer than two roads
/// or no resamples.
fn resampled_optima<const N: usize>(
    j: &[Vec<f64>],
    resamples: usize,
    rng: &mut ChaCha8Rng,
    optimum: impl Fn(&[f64]) -> [f64; N],
) -> Option<([f64; N], Vec<[f64; N]>)> {
    let roads = j.first().map_or(0, Vec::len);
    if roads < 2 || resamples == 0 {
        return None;
    }
    let mean_curve = |pick: &[usize]| -> Vec<f64> {
        j.iter()
            .map(|row| pick.iter().map(|&r| row[r]).sum::<f64>() / pick.len() as f64)
            .collect()
    };
    let all: Vec<usize> = (0..roads).collect();
    let scan = optimum(&mean_curve(&all));
    let optima = (0..resamples)
        .map(|_| {
            let pick: Vec<usize> = (0..roads)
                .map(|_| (rng.next_u64() % roads as u64) as usize)
                .collect();
            optimum(&mean_curve(&pick))
        })
        .collect();
    Some((scan, optima))
}

/// The 2.5 % and 97.5 % percentiles of `optima` (the nearest ranks).
fn percentile_interval(mut optima: Vec<f64>) -> [f64; 2] {
    optima.sort_by(f64::total_cmp);
    let q =
        |p: f64| optima[((p * (optima.len() - 1) as f64).round() as usize).min(optima.len() - 1)];
    [q(0.025), q(0.975)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn against_hand_computed_values() {
        let xs = [1.0, 2.0, 4.0, 9.0];
        assert_eq!(mean(&xs), 4.0);
        // Deviations -3, -2, 0, 5: sum of squares 38, over n - 1 = 3.
        assert_eq!(sample_variance(&xs, 4.0), 38.0 / 3.0);
        assert_eq!(standard_error(&xs), (38.0f64 / 3.0 / 4.0).sqrt());
        assert_eq!(standard_error(&[3.0]), 0.0);
        assert!(mean(&[]).is_nan());
        assert!(standard_error(&[1.0, f64::NAN]).is_nan());
    }

    #[test]
    fn resolved_compares_the_interval_with_the_nearest_change() {
        let optima = [10.0, 14.0, 30.0];
        let ci = [Some([8.0, 11.0]), Some([12.0, 17.0]), None];
        // Changes: 4 at the first, min(4, 16) = 4 at the second; the third has no interval.
        assert_eq!(resolved(&optima, &ci), vec![Some(true), Some(false), None]);
        assert_eq!(resolved(&[10.0], &[Some([9.0, 11.0])]), vec![None]);
    }

    #[test]
    fn within_checks_both_sides_of_the_interval() {
        assert!(within([90.0, 110.0], 100.0, 10.0));
        assert!(!within([89.0, 105.0], 100.0, 10.0));
        assert!(!within([95.0, 111.0], 100.0, 10.0));
        assert!(!within([f64::NAN, 100.0], 100.0, 10.0));
    }

    #[test]
    fn a_failed_neighbour_leaves_the_best_sample() {
        let ks = [1.0, 2.0, 4.0];
        assert_eq!(curve_minimum(&ks, &[f64::INFINITY, 1.0, 3.0]), 2.0);
    }

    /// On a separable bowl J = (ln x − ln 30)² + 2 (ln y − ln 7)² plus a road's offset, the
    /// grid's optimum is the bowl's (the parabola through three log-spaced samples is exact),
    /// and resampling offsets that do not depend on the point leaves every interval a point.
    #[test]
    fn the_grid_bootstrap_finds_a_separable_bowl() {
        let (xs, ys) = (log_scan(1.0, 1e3, 21), log_scan(1.0, 1e2, 17));
        let bowl = |x: f64, y: f64| (x / 30.0).ln().powi(2) + 2.0 * (y / 7.0).ln().powi(2);
        let j: Vec<Vec<f64>> = (xs.iter())
            .flat_map(|&x| {
                ys.iter()
                    .map(move |&y| (0..5).map(|r| bowl(x, y) + r as f64).collect())
            })
            .collect();
        let mut rng = rand::SeedableRng::seed_from_u64(3);
        let g = bootstrap_grid(&xs, &ys, &j, 50, &mut rng).unwrap();
        for (got, want) in g.scan.iter().zip([30.0, 7.0]) {
            assert!((got / want - 1.0).abs() < 1e-12, "{got} against {want}");
        }
        for (ci, want) in g.ci.iter().zip([30.0, 7.0]) {
            assert!(ci.iter().all(|c| (c / want - 1.0).abs() < 1e-12), "{ci:?}");
        }
    }

    #[test]
    fn one_road_gives_no_interval() {
        let ks = log_scan(1e3, 1e5, 5);
        let j: Vec<Vec<f64>> = ks.iter().map(|k| vec![*k]).collect();
        let mut rng = rand::SeedableRng::seed_from_u64(1);
        assert_eq!(bootstrap(&ks, &j, 100, &mut rng), None);
    }
}
