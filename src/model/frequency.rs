//! The linear quarter car in the frequency domain (paper eq. 9, MODEL.md §4): the variance of a
//! response is ∫ |H(2π v Ω)|² S(Ω) dΩ, Ω in cycles/m; its RMS is the square root.

use super::constraints::GAUSSIAN_PEAK_SIGMAS;
use super::iso2631;
use super::objective::{Summary, Weights};
use super::road::{Harmonics, RoadPsd};
use super::{Design, QuarterCar};
use crate::error::Error;
use nalgebra::Complex;
use serde::{Deserialize, Serialize};

/// Which frequency-domain form to evaluate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum FreqSum {
    /// ∫ over the band the harmonics cover, [ΔΩ, N ΔΩ]: an infinitely long road.
    Continuous,
    /// Σ over the N harmonics (the paper's "digit sum"): a long road of this harmonic set.
    Discrete,
}

/// Frequency responses of the linear quarter car to the road height z_r.
#[derive(Clone, Copy, Debug)]
pub struct LinearResponse {
    ms: f64,
    mu: f64,
    ks: f64,
    c: f64,
    kt: f64,
}

/// |H|² of the three outputs at one frequency.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Gains {
    /// Sprung-mass force m_s z̈_s per road height, (N/m)².
    pub sprung: f64,
    /// The same after the ISO 2631-1 Wk weighting, |Wk|² times `sprung`, (N/m)².
    pub weighted: f64,
    /// Tyre load k_t (z_u - z_r) per road height, (N/m)².
    pub tyre: f64,
    /// Suspension travel per road height (dimensionless)².
    pub travel: f64,
}

/// Second moments that the band integral and the harmonic sum accumulate output by output:
/// one quadrature serves every vehicle, whatever outputs it has.
pub trait Moments: Copy + Default {
    /// `f` of each output's pair of values in `self` and `other`.
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self;

    /// Whether `f` holds for each output's pair of values.
    fn all(&self, other: &Self, f: impl Fn(f64, f64) -> bool) -> bool;

    fn scaled(self, s: f64) -> Self {
        self.zip(self, |x, _| x * s)
    }

    fn plus(self, other: Self) -> Self {
        self.zip(other, |x, y| x + y)
    }

    /// Self, if every value is a finite number.
    fn finite(self) -> Option<Self> {
        self.all(&self, |x, _| x.is_finite()).then_some(self)
    }
}

impl Moments for Gains {
    fn zip(self, o: Gains, f: impl Fn(f64, f64) -> f64) -> Gains {
        Gains {
            sprung: f(self.sprung, o.sprung),
            weighted: f(self.weighted, o.weighted),
            tyre: f(self.tyre, o.tyre),
            travel: f(self.travel, o.travel),
        }
    }

    fn all(&self, o: &Gains, f: impl Fn(f64, f64) -> bool) -> bool {
        f(self.sprung, o.sprung)
            && f(self.weighted, o.weighted)
            && f(self.tyre, o.tyre)
            && f(self.travel, o.travel)
    }
}

impl LinearResponse {
    pub fn new(car: &QuarterCar, design: &Design) -> Self {
        LinearResponse {
            ms: car.sprung_mass,
            mu: car.unsprung_mass,
            ks: design.ks,
            c: design.damping,
            kt: car.tyre_stiffness,
        }
    }

    /// |H(ω)|² of each output per road height, ω in rad/s, from the harmonic balance of eq. 1-2
    /// with K = k_s + iωc:  (K - m_s ω²) Z_s = K Z_u  and
    /// (K + k_t - m_u ω²) Z_u - K Z_s = k_t Z_r. Travel X = Z_s - Z_u = m_s ω² Z_u / (K - m_s ω²)
    /// is formed directly, free of the cancellation of Z_s - Z_u at low frequency.
    pub fn gains(&self, omega: f64) -> Gains {
        let w2 = omega * omega;
        let k = Complex::new(self.ks, omega * self.c);
        let body = k - self.ms * w2; // K - m_s ω²
        let zu = self.kt / (k + self.kt - self.mu * w2 - k * k / body);
        let x = zu * (self.ms * w2) / body;
        // m_s z̈_s = -(k_s x + c ẋ) = -K X.
        let sprung = k * x;
        let tyre = (zu - 1.0) * self.kt;
        let wk = iso2631::wk_gain(omega / (2.0 * std::f64::consts::PI));
        Gains {
            sprung: sprung.norm_sqr(),
            weighted: sprung.norm_sqr() * wk * wk,
            tyre: tyre.norm_sqr(),
            travel: x.norm_sqr(),
        }
    }
}

/// Variances of the outputs at speed v (m/s) over the road `psd`; an error where they are not
/// finite numbers (inputs so extreme that the response overflows) or the band integral does not
/// converge within its budget.
pub fn variances(
    response: &LinearResponse,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
    form: FreqSum,
) -> Result<Gains, QuadratureError> {
    road_variances(|omega| response.gains(omega), psd, harmonics, speed, form)
}

/// ∫ |H(2π v Ω)|² S(Ω) dΩ of every output of `gains` (|H(ω)|², ω in rad/s) at speed v (m/s)
/// over the road `psd`, in the form `form` asks; an error as [`variances`] says.
pub fn road_variances<M: Moments>(
    gains: impl Fn(f64) -> M,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
    form: FreqSum,
) -> Result<M, QuadratureError> {
    let integrand =
        |omega: f64| gains(2.0 * std::f64::consts::PI * speed * omega).scaled(psd.at(omega));
    let g = match form {
        FreqSum::Discrete => (1..=harmonics.count).fold(M::default(), |acc, i| {
            let omega = i as f64 * harmonics.d_omega;
            acc.plus(integrand(omega).scaled(harmonics.d_omega))
        }),
        FreqSum::Continuous => band_integral(
            integrand,
            harmonics.d_omega,
            harmonics.max_omega(),
            psd.omega0,
        )?,
    };
    g.finite().ok_or(QuadratureError::NotFinite)
}

/// Why a frequency-domain variance has no value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuadratureError {
    /// The integrand or the integral is not a finite number.
    NotFinite,
    /// The adaptive rule did not converge within [`MAX_RULE_EVALUATIONS`].
    NotConverged,
}

impl std::fmt::Display for QuadratureError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            QuadratureError::NotFinite => "the response is not a finite number",
            QuadratureError::NotConverged => {
                "the band integral did not converge within its evaluation budget"
            }
        })
    }
}

/// Most Gauss-Legendre rule pairs one band integral may evaluate: a smooth response needs a
/// few hundred; this bounds the time an ill-posed one can take to well under a second.
pub const MAX_RULE_EVALUATIONS: usize = 100_000;

/// ∫ f over [lo, hi] on log-spaced panels (split at the PSD's kink), each refined by adaptive
/// Gauss-Legendre until the 10- and 5-point rules agree to 1e-12 of the whole integral (a first
/// pass estimates it), so resonance peaks are resolved and rounding noise is not chased.
/// Gives up on a non-finite integrand or after [`MAX_RULE_EVALUATIONS`].
pub fn band_integral<M: Moments>(
    f: impl Fn(f64) -> M,
    lo: f64,
    hi: f64,
    kink: f64,
) -> Result<M, QuadratureError> {
    let mut edges = vec![lo];
    if kink > lo && kink < hi {
        edges.push(kink);
    }
    edges.push(hi);
    let mut panels = Vec::new();
    for w in edges.windows(2) {
        let count = (((w[1] / w[0]).log10() * 64.0).ceil() as usize).max(1);
        let ratio = (w[1] / w[0]).powf(1.0 / count as f64);
        for p in 0..count {
            let a = w[0] * ratio.powi(p as i32);
            panels.push((a, if p + 1 == count { w[1] } else { a * ratio }));
        }
    }
    let estimate = panels
        .iter()
        .fold(M::default(), |acc, &(a, b)| acc.plus(rule(&f, a, b, &GL10)));
    let tol = estimate
        .finite()
        .ok_or(QuadratureError::NotFinite)?
        .scaled(1e-12 / panels.len() as f64);
    let mut budget = MAX_RULE_EVALUATIONS;
    panels.iter().try_fold(M::default(), |acc, &(a, b)| {
        Ok(acc.plus(adaptive(&f, a, b, &tol, 0, &mut budget)?))
    })
}

/// Gauss-Legendre nodes and weights on [-1, 1].
const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];
const GL10: [(f64, f64); 10] = [
    (-0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (-0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (-0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (-0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (-0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
];

fn rule<M: Moments>(f: &impl Fn(f64) -> M, a: f64, b: f64, nodes: &[(f64, f64)]) -> M {
    let (mid, half) = ((a + b) / 2.0, (b - a) / 2.0);
    nodes.iter().fold(M::default(), |acc, &(x, w)| {
        acc.plus(f(mid + half * x).scaled(w * half))
    })
}

fn adaptive<M: Moments>(
    f: &impl Fn(f64) -> M,
    a: f64,
    b: f64,
    tol: &M,
    depth: u32,
    budget: &mut usize,
) -> Result<M, QuadratureError> {
    *budget = budget.checked_sub(1).ok_or(QuadratureError::NotConverged)?;
    let fine = rule(f, a, b, &GL10)
        .finite()
        .ok_or(QuadratureError::NotFinite)?;
    let coarse = rule(f, a, b, &GL5);
    let error = fine.zip(coarse, |x, y| (x - y).abs());
    if depth >= 20 || error.all(tol, |e, t| e <= t) {
        Ok(fine)
    } else {
        let m = (a + b) / 2.0;
        let half = tol.scaled(0.5);
        Ok(adaptive(f, a, m, &half, depth + 1, budget)?.plus(adaptive(
            f,
            m,
            b,
            &half,
            depth + 1,
            budget,
        )?))
    }
}

/// P(X > threshold) for a zero-mean Gaussian of standard deviation `sd`: the linear model's
/// lift-off fraction, since its response to a Gaussian road is Gaussian.
pub fn gaussian_exceedance(threshold: f64, sd: f64) -> f64 {
    if sd <= 0.0 {
        return 0.0;
    }
    0.5 * erfc(threshold / (sd * std::f64::consts::SQRT_2))
}

/// Complementary error function (Numerical Recipes' erfcc, relative error < 1.2e-7).
fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}
/// The linear model's metrics at speed v from the road PSD (paper eq. 9); a_w from the Wk-weighted
/// sprung-mass force, a_w² = ∫ |Wk|² |H_sprung|² S dΩ / m_s². A Gaussian process has no
/// largest value: the peak travel is the level exceeded 0.27 % of the time,
/// [`GAUSSIAN_PEAK_SIGMAS`] × the RMS travel (what the constraints hold it to); lift-off is the
/// Gaussian tail.
pub fn frequency_domain_summary(
    car: &QuarterCar,
    design: &Design,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
    form: FreqSum,
    weights: &Weights,
) -> crate::error::Result<Summary> {
    let v = variances(
        &LinearResponse::new(car, design),
        psd,
        harmonics,
        speed,
        form,
    )
    .map_err(|e| {
        Error::invalid(
            "linear-model inputs",
            format!(
                "v = {speed:?} m/s, ks = {:?} N/m, c = {:?} N s/m, S(Ω0) = {:?} m³, m_s = {:?} kg, m_u = {:?} kg, k_t = {:?} N/m",
                design.ks, design.damping, psd.s0, car.sprung_mass, car.unsprung_mass, car.tyre_stiffness
            ),
            &format!("{e}: the inputs are out of the range the frequency domain can evaluate"),
        )
    })?;
    let j1_wk = v.weighted.sqrt();
    let j1 = weights.comfort_measure.pick(v.sprung.sqrt(), j1_wk);
    let j2 = v.tyre.sqrt();
    Ok(Summary {
        j: weights.combine(j1, j2),
        j1,
        j2,
        a_w: j1_wk / car.sprung_mass,
        j_stderr: 0.0,
        travel_rms: v.travel.sqrt(),
        travel_peak: GAUSSIAN_PEAK_SIGMAS * v.travel.sqrt(),
        lift_off_fraction: gaussian_exceedance(car.static_wheel_load(), j2),
        failed: 0,
        body: None,
    })
}
