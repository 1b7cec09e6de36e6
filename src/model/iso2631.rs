//! ISO 2631-1 whole-body vibration (MODEL.md §7): the Wk frequency weighting of Annex A, its
//! discrete-time twin for the time-domain kernel, and the comfort reactions of Annex C.
//!
//! Wk(s) = Hh · Hl · Ht · Hs, four second-order sections in the Laplace variable s (rad/s):
//! band limiting (high-pass f1 = 0.4 Hz, low-pass f2 = 100 Hz, Q = 1/√2), the
//! acceleration-velocity transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step
//! (f5 = 2.37 Hz, f6 = 3.35 Hz, Q5 = Q6 = 0.91). The step is written as the standard writes it,
//! (s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²): gain (f5/f6)² at 0 Hz, 1 at high frequency,
//! which is what gives Table 3's |Wk(1 Hz)| = 0.482.

use nalgebra::Complex;
use std::f64::consts::{PI, SQRT_2};

/// One analog second-order section H(s) = (b0 + b1 s + b2 s²) / (a0 + a1 s + a2 s²), s in rad/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnalogSection {
    pub b: [f64; 3],
    pub a: [f64; 3],
}

impl AnalogSection {
    /// H(s) at a complex s (rad/s).
    pub fn at(&self, s: Complex<f64>) -> Complex<f64> {
        let poly = |c: &[f64; 3]| (s * c[2] + c[1]) * s + c[0];
        poly(&self.b) / poly(&self.a)
    }

    /// Natural frequency of the denominator sqrt(a0 / a2), rad/s.
    fn omega_n(&self) -> f64 {
        (self.a[0] / self.a[2]).sqrt()
    }
}

/// ω = 2π f, rad/s.
fn omega(f_hz: f64) -> f64 {
    2.0 * PI * f_hz
}

/// The four sections of Wk (Annex A), in the order the cascade applies them.
pub fn wk_sections() -> [AnalogSection; 4] {
    let (w1, w2, w3, w4, w5, w6) = (
        omega(0.4),
        omega(100.0),
        omega(12.5),
        omega(12.5),
        omega(2.37),
        omega(3.35),
    );
    let (q1, q2, q4, q5, q6) = (1.0 / SQRT_2, 1.0 / SQRT_2, 0.63, 0.91, 0.91);
    [
        // Hh = s² / (s² + ω1 s/Q1 + ω1²).
        AnalogSection {
            b: [0.0, 0.0, 1.0],
            a: [w1 * w1, w1 / q1, 1.0],
        },
        // Hl = ω2² / (s² + ω2 s/Q2 + ω2²).
        AnalogSection {
            b: [w2 * w2, 0.0, 0.0],
            a: [w2 * w2, w2 / q2, 1.0],
        },
        // Ht = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²).
        AnalogSection {
            b: [1.0, 1.0 / w3, 0.0],
            a: [1.0, 1.0 / (q4 * w4), 1.0 / (w4 * w4)],
        },
        // Hs = (s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²).
        AnalogSection {
            b: [w5 * w5, w5 / q5, 1.0],
            a: [w6 * w6, w6 / q6, 1.0],
        },
    ]
}

/// Wk at frequency f (Hz), complex, so that a complex response can be weighted as it is (the
/// half car's outputs carry their phase until their |·|² is taken).
pub fn wk_response(f_hz: f64) -> Complex<f64> {
    let s = Complex::new(0.0, omega(f_hz));
    wk_sections()
        .iter()
        .fold(Complex::new(1.0, 0.0), |h, sec| h * sec.at(s))
}

/// |Wk| at frequency f (Hz).
pub fn wk_gain(f_hz: f64) -> f64 {
    wk_response(f_hz).norm()
}

/// One discrete section: the bilinear transform of an [`AnalogSection`], realised as a
/// trapezoidal state-variable filter (Zavalishin's TPT form, Simper's coefficients). Per sample
/// v0:
///
/// ```text
/// v3 = v0 - ic2;  v1 = ic1 - d1 ic1 + a2 v3;  v2 = ic2 + a2 ic1 + a3 v3
/// ic1 = 2 v1 - ic1;  ic2 = 2 v2 - ic2;  out = m0 v0 + m1 v1 + m2 v2
/// ```
///
/// Why not a direct-form biquad: at f1 = 0.4 Hz and dt = 2.5e-5 s its poles sit 4e-5 from z = 1,
/// and f32 coefficients a1 ≈ -2, a2 ≈ 1 cannot place them (the pole angle comes from
/// a1² - 4 a2 ≈ -8e-9, below their rounding). The state-variable form's coefficients are small
/// numbers of full relative precision (d1 = 1 - a1 of Simper's a1 is kept as such), so f32 holds
/// the pole to its own precision.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DigitalSection {
    pub d1: f64,
    pub a2: f64,
    pub a3: f64,
    pub m0: f64,
    pub m1: f64,
    pub m2: f64,
}

impl DigitalSection {
    /// The bilinear transform of `sec` for step `dt` (s), prewarped at the section's pole
    /// frequency ω_n, so that each corner (0.4, 100, 12.5 and 3.35 Hz) keeps its frequency and
    /// Q exactly; other frequencies are warped by tan(ω dt/2) / (ω dt/2) relative to the corner.
    pub fn bilinear(sec: &AnalogSection, dt: f64) -> Self {
        let wn = sec.omega_n();
        // H in S = s/ω_n: (c0 + c1 S + c2 S²) / (1 + k S + S²).
        let (c0, c1, c2) = (
            sec.b[0] / sec.a[0],
            sec.b[1] * wn / sec.a[0],
            sec.b[2] * wn * wn / sec.a[0],
        );
        let k = sec.a[1] * wn / sec.a[0];
        let g = (wn * dt / 2.0).tan();
        let gk = g * (g + k);
        let a1 = 1.0 / (1.0 + gk);
        let a2 = g * a1;
        // The SVF's outputs are high-, band- and low-pass: H = c2 HP + c1 BP + c0 LP with
        // HP = v0 - k v1 - v2, BP = v1, LP = v2.
        DigitalSection {
            d1: gk * a1,
            a2,
            a3: g * a2,
            m0: c2,
            m1: c1 - k * c2,
            m2: c0 - c2,
        }
    }

    /// The response at z = e^{jω dt}, ω in rad/s: the transfer function of the update above,
    /// from the coefficients alone (g = a2 / (1 - d1), g (g + k) = d1 / (1 - d1)), so that a test
    /// of the update against it also checks [`DigitalSection::bilinear`].
    pub fn at(&self, omega: f64, dt: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, omega * dt);
        let a1 = 1.0 - self.d1;
        let g = self.a2 / a1;
        let k = self.d1 / a1 / g - g;
        // Each trapezoidal integrator is 1/S with S = (1/g) (z - 1)/(z + 1); per unit input
        // the band- and low-pass outputs v1, v2 are S/D and 1/D, D = S² + k S + 1.
        let s = (z - 1.0) / (z + 1.0) / g;
        let den = s * s + s * k + 1.0;
        (s * self.m1 + self.m2) / den + self.m0
    }
}

/// The discrete Wk cascade for one step dt (s), in f64: the kernel casts it to its float type.
pub fn wk_digital(dt: f64) -> [DigitalSection; 4] {
    wk_sections().map(|s| DigitalSection::bilinear(&s, dt))
}

/// |Wk| of the discrete cascade at frequency f (Hz) for step dt (s).
pub fn wk_digital_gain(f_hz: f64, dt: f64) -> f64 {
    wk_digital(dt)
        .iter()
        .fold(Complex::new(1.0, 0.0), |h, s| h * s.at(omega(f_hz), dt))
        .norm()
}

/// The comfort reactions of ISO 2631-1 Annex C to a weighted RMS acceleration a_w.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reaction {
    NotUncomfortable,
    ALittleUncomfortable,
    FairlyUncomfortable,
    Uncomfortable,
    VeryUncomfortable,
    ExtremelyUncomfortable,
}

impl Reaction {
    /// Every reaction, mildest first.
    pub const ALL: [Reaction; 6] = [
        Reaction::NotUncomfortable,
        Reaction::ALittleUncomfortable,
        Reaction::FairlyUncomfortable,
        Reaction::Uncomfortable,
        Reaction::VeryUncomfortable,
        Reaction::ExtremelyUncomfortable,
    ];

    /// The band [lo, hi) of a_w (m/s²) the standard gives this reaction; the bands overlap.
    pub fn band(self) -> (f64, f64) {
        match self {
            Reaction::NotUncomfortable => (0.0, 0.315),
            Reaction::ALittleUncomfortable => (0.315, 0.63),
            Reaction::FairlyUncomfortable => (0.5, 1.0),
            Reaction::Uncomfortable => (0.8, 1.6),
            Reaction::VeryUncomfortable => (1.25, 2.5),
            Reaction::ExtremelyUncomfortable => (2.0, f64::INFINITY),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Reaction::NotUncomfortable => "not uncomfortable",
            Reaction::ALittleUncomfortable => "a little uncomfortable",
            Reaction::FairlyUncomfortable => "fairly uncomfortable",
            Reaction::Uncomfortable => "uncomfortable",
            Reaction::VeryUncomfortable => "very uncomfortable",
            Reaction::ExtremelyUncomfortable => "extremely uncomfortable",
        }
    }
}

/// The reactions whose band holds a_w (m/s²): the mildest and the strongest, equal where a_w
/// lies in one band only. The bands overlap (0.5-0.63, 0.8-1, 1.25-1.6, 2-2.5 m/s² hold two),
/// and the standard does not say which to pick there, so both are reported. None for a_w that is
/// negative or not a number.
pub fn reactions(a_w: f64) -> Option<(Reaction, Reaction)> {
    let holds = |r: &&Reaction| {
        let (lo, hi) = r.band();
        a_w >= lo && a_w < hi
    };
    let mut inside = Reaction::ALL.iter().filter(holds);
    let first = *inside.next()?;
    Some((first, *inside.next_back().unwrap_or(&first)))
}

/// The reaction range as text: "fairly uncomfortable" or
/// "fairly uncomfortable-uncomfortable"; "-" where a_w has none.
pub fn reaction_text(a_w: f64) -> String {
    match reactions(a_w) {
        None => "-".into(),
        Some((a, b)) if a == b => a.name().into(),
        Some((a, b)) => format!("{}-{}", a.name(), b.name()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reactions_in_the_overlaps_name_both_bands() {
        assert_eq!(reaction_text(0.1), "not uncomfortable");
        assert_eq!(
            reaction_text(0.55),
            "a little uncomfortable-fairly uncomfortable"
        );
        assert_eq!(reaction_text(3.0), "extremely uncomfortable");
        assert_eq!(reaction_text(f64::NAN), "-");
        assert_eq!(reaction_text(-1.0), "-");
        // Every a_w >= 0 has a reaction: the bands cover [0, inf) without gaps.
        for i in 0..4000 {
            assert!(reactions(i as f64 * 1e-3).is_some());
        }
    }
}
