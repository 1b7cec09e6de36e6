//! The PSD of road profiles estimated from their heights: a check of the generator against the
//! target spectrum (harmonic roads), and the spectrum of a measured road.

use super::{Harmonics, RoadProfile};
use crate::stats;
use rustfft::num_complex::Complex;
use std::f64::consts::PI;
use std::fmt;

/// How a [`PsdEstimate`] was made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PsdMethod {
    /// The periodogram over one period 1/ΔΩ, averaged over `realisations`.
    Periodogram { realisations: usize },
    /// Welch's average of `segments` Hann-windowed segments, each `segment_m` metres long.
    Welch { segments: usize, segment_m: f64 },
    /// No profile was given.
    NoProfile,
    /// The profiles are shorter than four half-overlapping segments of 16 samples.
    TooShort,
}

impl fmt::Display for PsdMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PsdMethod::Periodogram { realisations } => write!(
                f,
                "periodogram over one period 1/ΔΩ, mean of {realisations} realisation{}",
                if realisations == 1 { "" } else { "s" }
            ),
            PsdMethod::Welch {
                segments,
                segment_m,
            } => write!(f, "Welch, {segments} Hann segments of {segment_m:.1} m"),
            PsdMethod::NoProfile => f.write_str("no profile"),
            PsdMethod::TooShort => f.write_str("profile too short for a Welch estimate"),
        }
    }
}

/// A PSD estimated from road profiles.
#[derive(Clone, Debug, PartialEq)]
pub struct PsdEstimate {
    /// Spatial frequencies Ω, cycles/m.
    pub omega: Vec<f64>,
    /// Mean estimate S(Ω) over the profiles, m³.
    pub psd: Vec<f64>,
    pub method: PsdMethod,
}

impl PsdEstimate {
    fn empty(method: PsdMethod) -> Self {
        PsdEstimate {
            omega: Vec::new(),
            psd: Vec::new(),
            method,
        }
    }
}

/// The PSD of road profiles. Harmonic roads (`harmonics` given) are periodic with period
/// 1/ΔΩ: each is sampled over exactly one period and its periodogram S(Ω_k) = 2 |Z_k|² /
/// (M² ΔΩ) is read at the harmonics Ω_k = k ΔΩ, k = 1..N (exact for a sum of harmonics, so
/// this checks the generator). Other profiles (measured) get a Welch estimate over their
/// length: Hann-windowed segments of a power of two samples, half overlapping, at least four.
pub fn psd_estimate(profiles: &[RoadProfile], harmonics: Option<&Harmonics>) -> PsdEstimate {
    match harmonics {
        Some(h) => periodogram(profiles, h),
        None => welch(profiles),
    }
}

/// The one-sided power of each bin k = 1..=`bins` of `z` (FFT in place), summed into `sum` with
/// the factor `scale`. The spectra are summed, not kept, so that memory stays one spectrum
/// however many roads there are.
fn add_power(fft: &dyn rustfft::Fft<f64>, z: &mut [Complex<f64>], scale: f64, sum: &mut [f64]) {
    fft.process(z);
    for (k, s) in sum.iter_mut().enumerate() {
        *s += 2.0 * z[k + 1].norm_sqr() * scale;
    }
}

fn periodogram(profiles: &[RoadProfile], h: &Harmonics) -> PsdEstimate {
    let m = (8 * h.count).next_power_of_two().max(64);
    let bins = h.count.min(m / 2 - 1);
    let fft = rustfft::FftPlanner::new().plan_fft_forward(m);
    let mut sum = vec![0.0; bins];
    for p in profiles {
        let mut z: Vec<Complex<f64>> = (0..m)
            .map(|j| Complex::new(p.at(j as f64 / (m as f64 * h.d_omega)), 0.0))
            .collect();
        add_power(&*fft, &mut z, 1.0 / ((m * m) as f64 * h.d_omega), &mut sum);
    }
    let n = profiles.len().max(1) as f64;
    PsdEstimate {
        omega: (1..=bins).map(|k| k as f64 * h.d_omega).collect(),
        psd: sum.iter().map(|s| s / n).collect(),
        method: PsdMethod::Periodogram {
            realisations: profiles.len(),
        },
    }
}

/// The largest power of two m ≥ 16 with at least four half-overlapping segments in `samples`.
fn welch_segment(samples: usize) -> Option<usize> {
    let mut m = 16usize;
    while (2 * m) * 5 / 2 <= samples {
        m *= 2;
    }
    (m * 5 / 2 <= samples).then_some(m)
}

fn welch(profiles: &[RoadProfile]) -> PsdEstimate {
    let Some(first) = profiles.first() else {
        return PsdEstimate::empty(PsdMethod::NoProfile);
    };
    let spacing = first.spacing();
    let samples = profiles
        .iter()
        .map(|p| (p.length() / spacing).floor() as usize + 1)
        .min()
        .unwrap_or(0);
    let Some(m) = welch_segment(samples) else {
        return PsdEstimate::empty(PsdMethod::TooShort);
    };
    let window: Vec<f64> = (0..m)
        .map(|j| 0.5 * (1.0 - (2.0 * PI * j as f64 / m as f64).cos()))
        .collect();
    let u: f64 = window.iter().map(|w| w * w).sum();
    let fft = rustfft::FftPlanner::new().plan_fft_forward(m);
    let mut sum = vec![0.0; m / 2 - 1];
    let mut segments = 0usize;
    for p in profiles {
        let z: Vec<f64> = (0..samples).map(|j| p.at(j as f64 * spacing)).collect();
        for seg in (0..=samples - m).step_by(m / 2).map(|s| &z[s..s + m]) {
            let mean = stats::mean(seg);
            let mut buf: Vec<Complex<f64>> = seg
                .iter()
                .zip(&window)
                .map(|(v, w)| Complex::new((v - mean) * w, 0.0))
                .collect();
            add_power(&*fft, &mut buf, spacing / u, &mut sum);
            segments += 1;
        }
    }
    PsdEstimate {
        omega: (1..sum.len() + 1)
            .map(|k| k as f64 / (m as f64 * spacing))
            .collect(),
        psd: sum.iter().map(|s| s / segments as f64).collect(),
        method: PsdMethod::Welch {
            segments,
            segment_m: m as f64 * spacing,
        },
    }
}
