//! The scheduled drive against fixed stiffnesses on the same roads: the best fixed k_s (a log
//! scan, refined by Brent's method on the mean J; the half car's (k_f, k_r) by a 2-D log grid
//! refined by Nelder-Mead) and the classic one, with the schedule's paired gain over each.

use super::actuator::StiffnessLaw;
use super::course::DriveSetup;
use crate::error::Result;
use crate::model::objective::Summary;
use crate::model::{Design, HalfCarDesign, HalfCarMetrics, Metrics, Weights};
use crate::optim::brent_min;
use crate::stats::{improvement_pct, log_scan};

/// Points of the log scan that brackets the best fixed k_s: J(k_s) is unimodal over the bounds,
/// so the scan only has to find the cell the minimum is in, and Brent's method refines it.
const SCAN_POINTS: usize = 9;

/// Brent's tolerance in ln k_s: k_s to 1e-4 relative.
const LOG_KS_TOL: f64 = 1e-4;

/// Drives the search for the best fixed k_s plans ahead: the scan's and the last one at the
/// best k_s (Brent's steps are not known ahead).
pub const PLANNED: usize = SCAN_POINTS + 1;

/// Counts a run's drives as they end and tells `report` (drives done, drives planned); Brent's
/// steps join the plan as they are taken.
pub struct Tally<'a> {
    done: usize,
    planned: usize,
    report: &'a mut dyn FnMut(usize, usize),
}

impl<'a> Tally<'a> {
    /// `planned` drives to come, told at once as none done.
    pub fn new(planned: usize, report: &'a mut dyn FnMut(usize, usize)) -> Self {
        report(0, planned);
        Tally {
            done: 0,
            planned,
            report,
        }
    }

    /// One more drive than planned.
    fn plan_one(&mut self) {
        self.planned += 1;
    }

    /// One drive ended.
    pub fn drove(&mut self) {
        self.done += 1;
        (self.report)(self.done, self.planned);
    }
}

/// A fixed stiffness's drive.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedDrive {
    /// k_s, N/m.
    pub ks: f64,
    /// One per road realisation.
    pub metrics: Vec<Metrics>,
}

/// The best fixed k_s over the drive: the lowest mean J over `bounds` (N/m), each drive told to
/// `tally` (whose plan holds [`PLANNED`] of them). Returns it with the number of drives the
/// search took.
pub fn best_fixed(
    setup: &DriveSetup,
    design: &Design,
    bounds: [f64; 2],
    weights: &Weights,
    tally: &mut Tally<'_>,
) -> Result<(FixedDrive, usize)> {
    let mean_j = |ks: f64, tally: &mut Tally<'_>| {
        let j = Summary::of(&fixed(setup, design, ks).metrics, weights).j;
        tally.drove();
        j
    };
    let ks = log_scan(bounds[0], bounds[1], SCAN_POINTS);
    let j: Vec<f64> = ks.iter().map(|&k| mean_j(k, tally)).collect();
    let best: usize = (0..j.len())
        .min_by(|&a, &b| j[a].total_cmp(&j[b]))
        .expect("a non-empty scan");
    let (low, high) = (ks[best.saturating_sub(1)], ks[(best + 1).min(ks.len() - 1)]);
    let step = |x: f64| {
        tally.plan_one();
        mean_j(x.exp(), tally)
    };
    let (log_ks, _, evaluations) = brent_min(step, low.ln(), high.ln(), LOG_KS_TOL)?;
    crate::signal::check()?;
    let best = fixed(setup, design, log_ks.exp());
    tally.drove();
    Ok((best, SCAN_POINTS + evaluations + 1))
}

/// The drive at a fixed k_s (N/m).
pub fn fixed(setup: &DriveSetup, design: &Design, ks: f64) -> FixedDrive {
    FixedDrive {
        ks,
        metrics: setup.drive(StiffnessLaw::Fixed(ks), design),
    }
}

/// Points per axle of the half car's log grid over the bounds (the grid's cell holding the
/// best point seeds the simplex).
const AXLE_GRID: usize = 5;

/// Nelder-Mead also stops where the simplex's J agree to this, relative: the best fixed J is then
/// known far better than any gain is reported (1e-4 %), where a flat valley would take the
/// simplex many more drives to shrink to [`LOG_KS_TOL`] along it.
const J_TOL: f64 = 1e-10;

/// The simplex of a restart, in ln k: 1 % in k, a hundred times the tolerance.
const RESTART_SIZE: f64 = 1e-2;

/// Most Nelder-Mead drives after the grid: a simplex in two dimensions shrinks from half a grid
/// cell (0.69 in ln k over the default bounds) to [`LOG_KS_TOL`] in 40-60 of them.
const MAX_SIMPLEX_DRIVES: usize = 120;

/// Drives the search for the half car's best fixed (k_f, k_r) plans ahead: the grid's
/// (Nelder-Mead's steps are not known ahead; the best is not driven again).
pub const PLANNED_AXLES: usize = AXLE_GRID * AXLE_GRID;

/// A fixed stiffness per axle: the half car's drive.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedAxles {
    /// k_f, k_r, N/m.
    pub ks: [f64; 2],
    /// One per road realisation.
    pub metrics: Vec<HalfCarMetrics>,
}

/// The half car's drive at fixed k_f, k_r (N/m).
pub fn fixed_axles(setup: &DriveSetup, design: &HalfCarDesign, ks: [f64; 2]) -> FixedAxles {
    FixedAxles {
        ks,
        metrics: setup.drive_half_car(ks.map(StiffnessLaw::Fixed), design),
    }
}

/// The car's terms of each road's half-car metrics (J, J1, J2 are the car's).
pub fn car_metrics(metrics: &[HalfCarMetrics]) -> Vec<Metrics> {
    metrics.iter().map(|m| m.car).collect()
}

/// One point of the (ln k_f, ln k_r) search and its drive.
#[derive(Clone, Debug)]
struct Point {
    u: [f64; 2],
    j: f64,
    drive: FixedAxles,
}

/// The half car's best fixed (k_f, k_r) over the drive: the lowest mean J with each axle within
/// `bounds` (N/m). A 5 × 5 grid log-spaced over the bounds finds the basin; Nelder-Mead in
/// (ln k_f, ln k_r) from the best grid point (a simplex of half a grid cell along each axis, a
/// point beyond a bound mirrored back inside it) refines it until every vertex is within
/// [`LOG_KS_TOL`] of the best in each ln k or their J agree to [`J_TOL`], restarted from its
/// result with a simplex of [`RESTART_SIZE`] until a restart ends where it began, or after
/// [`MAX_SIMPLEX_DRIVES`]. Each drive is told to `tally` (whose plan holds [`PLANNED_AXLES`] of
/// them). Returns the best with the number of drives the search took.
pub fn best_fixed_axles(
    setup: &DriveSetup,
    design: &HalfCarDesign,
    bounds: [f64; 2],
    weights: &Weights,
    tally: &mut Tally<'_>,
) -> Result<(FixedAxles, usize)> {
    let (lo, hi) = (bounds[0].ln(), bounds[1].ln());
    let drives = std::cell::Cell::new(0);
    let eval = |u: [f64; 2], tally: &mut Tally<'_>| {
        // Mirrored back into the bounds: a point clamped onto a bound would flatten the
        // simplex against it.
        let u = u.map(|x| {
            let x = if x > hi { 2.0 * hi - x } else { x };
            let x = if x < lo { 2.0 * lo - x } else { x };
            x.clamp(lo, hi)
        });
        let drive = fixed_axles(setup, design, u.map(f64::exp));
        let j = Summary::of(&car_metrics(&drive.metrics), weights).j;
        tally.drove();
        drives.set(drives.get() + 1);
        Point { u, j, drive }
    };
    let ks = crate::stats::log_scan(bounds[0], bounds[1], AXLE_GRID);
    let mut grid = Vec::with_capacity(AXLE_GRID * AXLE_GRID);
    for &kf in &ks {
        for &kr in &ks {
            grid.push(eval([kf.ln(), kr.ln()], tally));
        }
    }
    let mut best = (grid.into_iter())
        .min_by(|p, q| p.j.total_cmp(&q.j))
        .expect("a non-empty grid");
    // Nelder-Mead from the best grid point, then restarted from its result with a simplex of
    // RESTART_SIZE until a restart ends where it began: a simplex can collapse (onto a bound,
    // or flat along a valley) short of the minimum, and a fresh one leaves it (expanding where
    // the minimum is far).
    let mut size = (hi - lo) / (AXLE_GRID - 1) as f64 / 2.0;
    loop {
        let start = best.u;
        best = simplex_search(best, size, [lo, hi], &eval, &drives, tally)?;
        let moved = (0..2)
            .map(|i| (best.u[i] - start[i]).abs())
            .fold(0.0, f64::max);
        if moved < LOG_KS_TOL || drives.get() >= PLANNED_AXLES + MAX_SIMPLEX_DRIVES {
            break;
        }
        size = RESTART_SIZE;
    }
    crate::signal::check()?;
    Ok((best.drive, drives.get()))
}

/// Nelder-Mead in (ln k_f, ln k_r) from `best` with a simplex of `size` along each axis (toward
/// the inside of `bounds`), every point by `eval`, until every vertex is within [`LOG_KS_TOL`] of
/// the best in each ln k, their J agree to [`J_TOL`], or `drives` reaches the search's budget.
/// Returns the best vertex.
fn simplex_search(
    best: Point,
    size: f64,
    [lo, hi]: [f64; 2],
    eval: &dyn Fn([f64; 2], &mut Tally<'_>) -> Point,
    drives: &std::cell::Cell<usize>,
    tally: &mut Tally<'_>,
) -> Result<Point> {
    let along = |axis: usize| {
        let mut u = best.u;
        u[axis] += if u[axis] + size <= hi || u[axis] - size < lo {
            size
        } else {
            -size
        };
        u
    };
    let (a, b) = (along(0), along(1));
    tally.plan_one();
    let pa = eval(a, tally);
    tally.plan_one();
    let pb = eval(b, tally);
    let mut simplex = [best, pa, pb];
    let by_j = |simplex: &mut [Point; 3]| simplex.sort_by(|p, q| p.j.total_cmp(&q.j));
    by_j(&mut simplex);
    while drives.get() < PLANNED_AXLES + MAX_SIMPLEX_DRIVES {
        crate::signal::check()?;
        let spread = (simplex[1..].iter())
            .flat_map(|p| (0..2).map(|i| (p.u[i] - simplex[0].u[i]).abs()))
            .fold(0.0, f64::max);
        let j_spread = (simplex[2].j - simplex[0].j) / simplex[0].j;
        if spread < LOG_KS_TOL || j_spread <= J_TOL {
            break;
        }
        let centroid = [0, 1].map(|i| (simplex[0].u[i] + simplex[1].u[i]) / 2.0);
        let worst = simplex[2].u;
        // The point centroid + t (worst - centroid): t = -1 reflects the worst vertex, -2
        // expands, -1/2 and 1/2 contract outside and inside.
        let step = |t: f64, tally: &mut Tally<'_>| {
            tally.plan_one();
            eval(
                [0, 1].map(|i| centroid[i] + t * (worst[i] - centroid[i])),
                tally,
            )
        };
        let reflected = step(-1.0, tally);
        if reflected.j < simplex[0].j {
            let expanded = step(-2.0, tally);
            simplex[2] = match expanded.j < reflected.j {
                true => expanded,
                false => reflected,
            };
        } else if reflected.j < simplex[1].j {
            simplex[2] = reflected;
        } else {
            let (t, bar) = match reflected.j < simplex[2].j {
                true => (-0.5, reflected.j),
                false => (0.5, simplex[2].j),
            };
            let contracted = step(t, tally);
            if contracted.j < bar {
                simplex[2] = contracted;
            } else {
                // Shrink toward the best vertex.
                for k in 1..3 {
                    let u = [0, 1].map(|i| (simplex[0].u[i] + simplex[k].u[i]) / 2.0);
                    tally.plan_one();
                    simplex[k] = eval(u, tally);
                }
            }
        }
        by_j(&mut simplex);
    }
    let [best, ..] = simplex;
    Ok(best)
}

/// The gain of one drive over another on the same roads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gain {
    /// (J_reference - J) / J_reference of the means, %.
    pub pct: f64,
    /// Its paired standard error over the realisations, % (None with one road or a failure).
    pub stderr_pct: Option<f64>,
    /// Its 95 % interval, gain ± t(0.975, R - 1) × standard error, %.
    pub ci_pct: Option<[f64; 2]>,
}

impl Gain {
    pub fn of(drive: &[Metrics], reference: &[Metrics], weights: &Weights) -> Self {
        let pct = improvement_pct(
            Summary::of(reference, weights).j,
            Summary::of(drive, weights).j,
        );
        let stderr_pct = weights.paired_gain_stderr(drive, reference);
        let ci_pct = stderr_pct.map(|se| {
            let half = student_t_975(drive.len() - 1) * se;
            [pct - half, pct + half]
        });
        Gain {
            pct,
            stderr_pct,
            ci_pct,
        }
    }
}

/// The 0.975 quantile of Student's t with `dof` >= 1 degrees of freedom: where the two-sided
/// probability reaches 0.95, by bisection (to the last bit) on its closed form.
pub fn student_t_975(dof: usize) -> f64 {
    if dof == 0 {
        return f64::NAN;
    }
    // t(0.975, 1) = 12.7 is the largest.
    let (mut lo, mut hi) = (0.0f64, 100.0f64);
    while hi - lo > 1e-15 * hi {
        let mid = 0.5 * (lo + hi);
        if t_two_sided(mid, dof) < 0.95 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// P(|T| <= t) for Student's t with `dof` >= 1 degrees of freedom, in closed form (Abramowitz &
/// Stegun 26.7.3-4) with θ = atan(t / √ν): odd ν, (2/π)(θ + sin θ cos θ Σ); even ν, sin θ Σ; the
/// sums' terms grow by (2k)/(2k+1) cos²θ and (2k-1)/(2k) cos²θ.
fn t_two_sided(t: f64, dof: usize) -> f64 {
    let theta = (t / (dof as f64).sqrt()).atan();
    let (sin, cos) = theta.sin_cos();
    let c2 = cos * cos;
    let series = |terms: usize, ratio: fn(f64) -> f64| {
        let mut term = 1.0;
        let mut sum = 0.0;
        for k in 0..terms {
            if k > 0 {
                term *= ratio(k as f64) * c2;
            }
            sum += term;
        }
        sum
    };
    if dof % 2 == 1 {
        let sum = series((dof - 1) / 2, |k| 2.0 * k / (2.0 * k + 1.0));
        2.0 / std::f64::consts::PI * (theta + sin * cos * sum)
    } else {
        sin * series(dof / 2, |k| (2.0 * k - 1.0) / (2.0 * k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// P(T <= t) for ν degrees of freedom by Simpson's rule on the density (an independent
    /// computation of the quantile's definition).
    fn t_cdf(t: f64, nu: f64) -> f64 {
        let ln_c = ln_gamma((nu + 1.0) / 2.0)
            - ln_gamma(nu / 2.0)
            - 0.5 * (nu * std::f64::consts::PI).ln();
        let density = |x: f64| (ln_c - (nu + 1.0) / 2.0 * (1.0 + x * x / nu).ln()).exp();
        let n = 20_000;
        let h = t / n as f64;
        let sum: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * density(i as f64 * h)
            })
            .sum();
        0.5 + sum * h / 3.0
    }

    /// ln Γ(x) by Stirling's series after shifting x above 10.
    fn ln_gamma(mut x: f64) -> f64 {
        let mut shift = 0.0;
        while x < 10.0 {
            shift -= x.ln();
            x += 1.0;
        }
        shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * std::f64::consts::PI).ln() + 1.0 / (12.0 * x)
            - 1.0 / (360.0 * x.powi(3))
            + 1.0 / (1260.0 * x.powi(5))
    }

    #[test]
    fn t_quantile_has_the_t_distribution_probability() {
        for dof in [1, 2, 3, 4, 7, 15, 63] {
            let q = student_t_975(dof);
            let p = t_cdf(q, dof as f64);
            assert!((p - 0.975).abs() < 1e-8, "ν {dof}: P(T <= {q}) = {p}");
        }
    }

    #[test]
    fn gain_is_paired_over_roads() {
        let m = |j1: f64, j2: f64| Metrics {
            j1,
            j2,
            ..Metrics::default()
        };
        let w = Weights {
            comfort: 0.0,
            road_holding: 1.0,
            ..Weights::default()
        };
        let reference = [m(0.0, 100.0), m(0.0, 200.0), m(0.0, 300.0)];
        let drive = [m(0.0, 99.0), m(0.0, 197.0), m(0.0, 298.0)];
        let g = Gain::of(&drive, &reference, &w);
        // Mean J 200 vs 198; differences 1, 3, 2 with standard error sqrt(1 / 3).
        assert!((g.pct - 1.0).abs() < 1e-12);
        let se = (1.0f64 / 3.0).sqrt() / 200.0 * 100.0;
        assert!((g.stderr_pct.unwrap() - se).abs() < 1e-12);
        let ci = g.ci_pct.unwrap();
        assert!((ci[1] - ci[0] - 2.0 * student_t_975(2) * se).abs() < 1e-12);
    }
}
