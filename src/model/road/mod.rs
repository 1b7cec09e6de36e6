//! Random roads (MODEL.md §3): the displacement PSD, realisations as sums of harmonics, and the
//! spatial profile that every speed reads at x = v t.
//!
//! A realisation is built once, as a fine uniform grid of heights and slopes over one period
//! (an inverse FFT of the harmonics), and read by cubic Hermite interpolation: exact slopes make
//! the interpolation error O((2π Ω h)^4 / 384), far below 1e-7 of J with the default grid. Measured
//! profiles are put on the same kind of grid. [`psd_estimate`] reads the spectrum back from
//! profiles.

mod psd_estimate;
pub use psd_estimate::{psd_estimate, PsdEstimate, PsdMethod};

use crate::error::{parse_error, positive, read_text, Error, Result};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::f64::consts::PI;
use std::path::Path;

/// Road roughness class, ISO 8608 ladder: S(Ω0) = 16e-6 m^3 × 4^k for A, B, C, ...
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum RoadClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl RoadClass {
    /// PSD level at the reference frequency, m^3.
    pub fn s0(self) -> f64 {
        16e-6 * 4f64.powi(self as i32)
    }

    pub fn parse(text: &str) -> Result<Self> {
        use clap::ValueEnum;
        RoadClass::from_str(text, true)
            .map_err(|_| Error::invalid("road class", text, "one of A, B, C, D, E, F, G, H"))
    }
}

/// Which PSD convention a road class refers to (MODEL.md §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum PsdConvention {
    /// The paper's: Ω0 = 1/(2π) cycles/m, n1 = 2, n2 = 1.5.
    Paper,
    /// ISO 8608: n0 = 0.1 cycles/m, one slope w = 2.
    Iso8608,
}

/// One-sided displacement PSD S(Ω) in spatial frequency Ω (cycles/m), m^3 (paper eq. 3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadPsd {
    /// S(Ω0), m^3.
    pub s0: f64,
    /// Reference spatial frequency Ω0, cycles/m.
    pub omega0: f64,
    /// Exponent below Ω0.
    pub n1: f64,
    /// Exponent above Ω0.
    pub n2: f64,
}

impl RoadPsd {
    pub fn new(convention: PsdConvention, class: RoadClass) -> Self {
        match convention {
            PsdConvention::Paper => RoadPsd {
                s0: class.s0(),
                omega0: 1.0 / (2.0 * PI),
                n1: 2.0,
                n2: 1.5,
            },
            PsdConvention::Iso8608 => RoadPsd {
                s0: class.s0(),
                omega0: 0.1,
                n1: 2.0,
                n2: 2.0,
            },
        }
    }

    pub fn validate(&self) -> Result<()> {
        positive("road S(Omega0)", self.s0, "m^3")?;
        positive("road Omega0", self.omega0, "cycles/m")?;
        for (name, n) in [("road n1", self.n1), ("road n2", self.n2)] {
            if !n.is_finite() {
                return Err(Error::invalid(name, n, "must be a finite exponent"));
            }
        }
        Ok(())
    }

    /// S(Ω), m^3, for Ω in cycles/m.
    pub fn at(&self, omega: f64) -> f64 {
        let n = if omega <= self.omega0 {
            self.n1
        } else {
            self.n2
        };
        self.s0 * (omega / self.omega0).powf(-n)
    }
}

/// The harmonic grid of a realisation: Ω_i = i ΔΩ, i = 1..=count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Harmonics {
    /// ΔΩ, cycles/m.
    pub d_omega: f64,
    /// Number of harmonics N.
    pub count: usize,
}

impl Default for Harmonics {
    /// The paper's ΔΩ = 0.011 cycles/m; N = 257 covers the ISO 8608 band up to 2.83 cycles/m.
    fn default() -> Self {
        Harmonics {
            d_omega: 0.011,
            count: 257,
        }
    }
}

impl Harmonics {
    pub fn validate(&self) -> Result<()> {
        positive("road delta Omega", self.d_omega, "cycles/m")?;
        if self.count == 0 || self.count > 1 << 20 {
            return Err(Error::invalid(
                "number of road harmonics",
                self.count,
                "must be between 1 and 1048576",
            ));
        }
        if self.max_omega() > MAX_SPATIAL_FREQUENCY {
            return Err(Error::invalid(
                "road harmonics",
                format!("{} × ΔΩ {:?} cycles/m", self.count, self.d_omega),
                &format!("reach {:?} cycles/m: at most {MAX_SPATIAL_FREQUENCY} cycles/m (wavelengths of 1 mm)", self.max_omega()),
            ));
        }
        Ok(())
    }

    /// Amplitude sqrt(2 S(Ω_i) ΔΩ) of harmonic i (1-based), m.
    pub fn amplitude(&self, psd: &RoadPsd, i: usize) -> f64 {
        (2.0 * psd.at(i as f64 * self.d_omega) * self.d_omega).sqrt()
    }

    /// Refuses a road `psd` makes overflow on this grid: the bound of its height Σ a_i must be
    /// a finite number, else every trajectory on it is non-finite (a level S(Ω0) near 1e308 m³,
    /// or a ΔΩ so small that S(ΔΩ) overflows).
    pub fn check_road(&self, psd: &RoadPsd) -> Result<()> {
        let height: f64 = (1..=self.count).map(|i| self.amplitude(psd, i)).sum();
        if height.is_finite() {
            return Ok(());
        }
        Err(Error::invalid(
            "road",
            format!("S(Omega0) {:e} m^3 with dOmega {:e} cycles/m", psd.s0, self.d_omega),
            &format!(
                "the road overflows: its harmonics' amplitudes sqrt(2 S(i dOmega) dOmega) sum to {height:e} m; use a PSD level (--psd-s0, --class) and --d-omega whose amplitudes are finite (class A: 16e-6 m^3, dOmega 0.011)"
            ),
        ))
    }

    /// The highest spatial frequency N ΔΩ, cycles/m.
    pub fn max_omega(&self) -> f64 {
        self.count as f64 * self.d_omega
    }
}

/// Phases of realisation `index` for `seed`: ChaCha8 (portable, identical on every machine and
/// version), stream = realisation index, each phase = 2π × (53 random bits) / 2^53.
pub fn random_phases(seed: u64, index: u64, count: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    (0..count)
        .map(|_| (rng.next_u64() >> 11) as f64 * (2.0 * PI / (1u64 << 53) as f64))
        .collect()
}

/// A road as heights z (m) and slopes dz/dx on a uniform grid of spacing `spacing` (m) from
/// x = 0, read by cubic Hermite interpolation. A harmonic road is periodic and stores one period.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadProfile {
    spacing: f64,
    /// Per grid point, (z, dz/dx · spacing): the Hermite data of a cell sit in two adjacent
    /// 16-byte entries (512 KiB a realisation at the default harmonics: built when read).
    points: Vec<[f64; 2]>,
    periodic: bool,
}

/// The inverse FFT of size m, planned once per process (planning costs more than a transform).
fn inverse_fft(m: usize) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
    static PLANNER: std::sync::OnceLock<std::sync::Mutex<rustfft::FftPlanner<f64>>> =
        std::sync::OnceLock::new();
    let planner = PLANNER.get_or_init(|| std::sync::Mutex::new(rustfft::FftPlanner::new()));
    // A poisoned lock only means another thread panicked while planning: the cache is intact.
    let mut planner = planner.lock().unwrap_or_else(|e| e.into_inner());
    planner.plan_fft_inverse(m)
}

/// Highest spatial frequency a road may hold, cycles/m: wavelengths under 1 mm are texture, not
/// road profile, and would need grids beyond any memory.
pub const MAX_SPATIAL_FREQUENCY: f64 = 1000.0;

/// Most memory the phases of a phase file may take once read, bytes (8 a phase; the profiles
/// are built from them one realisation at a time).
pub const PHASES_MEMORY_LIMIT: usize = 1 << 30;

/// Refuses a phase file of `realisations` rows of `harmonics` phases that would not fit.
pub fn check_phases_memory(realisations: usize, harmonics: usize) -> Result<()> {
    let need = realisations as f64 * harmonics as f64 * 8.0;
    if need > PHASES_MEMORY_LIMIT as f64 {
        return Err(Error::invalid(
            "road phases",
            format!("{realisations} rows of {harmonics}"),
            &format!(
                "they need {:.2} GB, above the limit of {:.2} GB: use fewer rows or harmonics",
                need / 1e9,
                PHASES_MEMORY_LIMIT as f64 / 1e9
            ),
        ));
    }
    Ok(())
}

/// Grid points per period of a harmonic road (a power of two for the FFT).
fn grid_size(count: usize) -> usize {
    // At least 64 points per shortest wavelength, and at least 2^15 points.
    (64 * count).next_power_of_two().max(1 << 15)
}

impl RoadProfile {
    /// The harmonic road z(x) = Σ a_i sin(2π i ΔΩ x + φ_i) (paper eq. 4 in space).
    pub fn from_harmonics(psd: &RoadPsd, harmonics: &Harmonics, phases: &[f64]) -> Self {
        let m = grid_size(phases.len());
        let period = 1.0 / harmonics.d_omega;
        // c_i = a_i e^{iφ_i}; z_j = Im Σ c_i e^{2πi·i·j/m}, slope_j = Re Σ d_i e^{...} with
        // d_i = 2π Ω_i c_i. Both are real signals, so one inverse FFT gives both:
        // X_i = (d_i + c_i)/2 and X_{m-i} = conj(d_i - c_i)/2 transform to slope_j + i z_j
        // (the harmonics stay below m/2, so the two halves do not overlap).
        let mut x = vec![Complex::new(0.0, 0.0); m];
        for (k, &phi) in phases.iter().enumerate() {
            let i = k + 1;
            let c = Complex::from_polar(harmonics.amplitude(psd, i), phi);
            let d = c * (2.0 * PI * i as f64 * harmonics.d_omega);
            x[i] += (d + c) * 0.5;
            x[m - i] += (d - c).conj() * 0.5;
        }
        inverse_fft(m).process(&mut x);
        RoadProfile::hermite(period / m as f64, m, |j| (x[j].im, x[j].re), true)
    }

    /// A measured profile (x_m, z_m) with spacing up to 5 cm, put on a uniform grid of the finest
    /// spacing found (at most 5 mm) by linear interpolation; slopes by central differences.
    pub fn from_measured(points: &[(f64, f64)]) -> Result<Self> {
        let x0 = points[0].0;
        let length = points[points.len() - 1].0 - x0;
        let finest = points
            .windows(2)
            .map(|p| p[1].0 - p[0].0)
            .fold(f64::INFINITY, f64::min);
        let n = (length / finest.min(0.005)).ceil() as usize;
        let spacing = length / n as f64;
        let mut k = 0;
        let height: Vec<f64> = (0..=n)
            .map(|j| {
                let x = x0 + j as f64 * spacing;
                while k + 2 < points.len() && points[k + 1].0 < x {
                    k += 1;
                }
                let (xa, za) = points[k];
                let (xb, zb) = points[k + 1];
                za + (zb - za) * ((x - xa) / (xb - xa)).clamp(0.0, 1.0)
            })
            .collect();
        let slope: Vec<f64> = (0..=n)
            .map(|j| {
                let (a, b) = (j.saturating_sub(1), (j + 1).min(n));
                (height[b] - height[a]) / ((b - a) as f64 * spacing)
            })
            .collect();
        Ok(RoadProfile::hermite(
            spacing,
            n + 1,
            |j| (height[j], slope[j]),
            false,
        ))
    }

    /// The cubic Hermite road through `m` grid points (height m, slope) of `spacing` (m); a
    /// periodic road also has the cell from its last point back to its first.
    fn hermite(
        spacing: f64,
        m: usize,
        point: impl Fn(usize) -> (f64, f64),
        periodic: bool,
    ) -> Self {
        let points = (0..m)
            .map(|i| {
                let (z, slope) = point(i);
                [z, slope * spacing]
            })
            .collect();
        RoadProfile {
            spacing,
            points,
            periodic,
        }
    }

    /// Grid cells: one per point on a periodic road, one fewer on a measured one.
    fn cells(&self) -> usize {
        self.points.len() - usize::from(!self.periodic)
    }

    /// Length covered, m (infinite for a periodic road).
    pub fn length(&self) -> f64 {
        if self.periodic {
            f64::INFINITY
        } else {
            self.cells() as f64 * self.spacing
        }
    }

    /// Grid spacing, m.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }

    /// Height z_r at distance x >= 0 (m), cubic Hermite between grid points.
    pub fn at(&self, x: f64) -> f64 {
        self.at_cell(x / self.spacing)
    }

    /// Heights at x = k · step (m) for k = 0..count: the sampling grid of a run, one multiply
    /// per sample (the divide and floor of [`RoadProfile::at`] were most of its cost).
    pub fn sample_uniform(&self, step: f64, count: usize) -> Vec<f64> {
        self.sample_uniform_from(0.0, step, count)
    }

    /// Heights at x = start + k · step (m) for k = 0..count, `start` >= 0 (any `start` on a
    /// periodic road: it is read one period on). From 0, exactly [`RoadProfile::sample_uniform`].
    pub fn sample_uniform_from(&self, start: f64, step: f64, count: usize) -> Vec<f64> {
        let period = self.cells() as f64 * self.spacing;
        let start = match self.periodic {
            true => start.rem_euclid(period),
            false => start,
        };
        let (first, ratio) = (start / self.spacing, step / self.spacing);
        (0..count)
            .map(|k| self.at_cell(first + k as f64 * ratio))
            .collect()
    }

    /// The length after which a periodic road repeats, m (None for a measured profile): the
    /// period [`RoadProfile::sample_uniform_from`] reads a start modulo.
    pub fn period(&self) -> Option<f64> {
        self.periodic.then(|| self.cells() as f64 * self.spacing)
    }

    /// Whether the road repeats (a harmonic road), so that it can be read at any x.
    pub fn is_periodic(&self) -> bool {
        self.periodic
    }

    /// Height at s >= 0 grid spacings from the start.
    #[inline]
    fn at_cell(&self, s: f64) -> f64 {
        // s >= 0, so truncation is the floor.
        let cell = s as usize;
        let m = self.cells();
        // The cell read, and the grid point its f is measured from.
        let (i, start) = if self.periodic {
            // Most reads are within the first period: no integer division.
            (if cell >= m { cell % m } else { cell }, cell)
        } else {
            // Past the end of a measured profile: the last cubic, extrapolated.
            let i = cell.min(m - 1);
            (i, i)
        };
        let [z0, d0] = self.points[i];
        let [z1, d1] = self.points[if i + 1 == self.points.len() { 0 } else { i + 1 }];
        let f = s - start as f64;
        // The Hermite cubic in powers of f.
        let c2 = 3.0 * (z1 - z0) - 2.0 * d0 - d1;
        let c3 = 2.0 * (z0 - z1) + d0 + d1;
        z0 + f * (d0 + f * (c2 + f * c3))
    }
}

/// The realisations a study drives on (common random numbers: every candidate gets the same).
/// Harmonic realisations are built when read, from their phases, so that a set of 10^6 roads
/// costs no memory until a chunk of it is prepared (a profile is 512 KiB at the default
/// harmonics).
#[derive(Clone, Debug)]
pub enum RoadSet {
    /// `count` realisations with the phases [`random_phases`]`(seed, index)`.
    Random {
        psd: RoadPsd,
        harmonics: Harmonics,
        count: usize,
        seed: u64,
    },
    /// Realisations with given phases (one row per realisation, one phase per harmonic).
    Phases {
        psd: RoadPsd,
        harmonics: Harmonics,
        phases: Vec<Vec<f64>>,
    },
    /// One measured road.
    Measured(RoadProfile),
}

impl RoadSet {
    /// `count` random realisations from `seed`.
    pub fn random(psd: &RoadPsd, harmonics: &Harmonics, count: usize, seed: u64) -> Result<Self> {
        if count == 0 {
            return Err(Error::invalid("roads", 0, "need at least 1 realisation"));
        }
        harmonics.validate()?;
        Ok(RoadSet::Random {
            psd: *psd,
            harmonics: *harmonics,
            count,
            seed,
        })
    }

    /// Realisations with given phases (one row per realisation).
    pub fn from_phases(psd: &RoadPsd, harmonics: &Harmonics, phases: Vec<Vec<f64>>) -> Self {
        RoadSet::Phases {
            psd: *psd,
            harmonics: *harmonics,
            phases,
        }
    }

    /// One measured road.
    pub fn measured(profile: RoadProfile) -> Self {
        RoadSet::Measured(profile)
    }

    pub fn len(&self) -> usize {
        match self {
            RoadSet::Random { count, .. } => *count,
            RoadSet::Phases { phases, .. } => phases.len(),
            RoadSet::Measured(_) => 1,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The harmonic grid of harmonic roads; None for a measured road.
    pub fn harmonics(&self) -> Option<Harmonics> {
        match self {
            RoadSet::Random { harmonics, .. } | RoadSet::Phases { harmonics, .. } => {
                Some(*harmonics)
            }
            RoadSet::Measured(_) => None,
        }
    }

    /// The phases of realisation `index` of a harmonic road (None for a measured one or past
    /// the end).
    pub fn phases(&self, index: usize) -> Option<Vec<f64>> {
        match self {
            RoadSet::Random {
                harmonics,
                count,
                seed,
                ..
            } => (index < *count).then(|| random_phases(*seed, index as u64, harmonics.count)),
            RoadSet::Phases { phases, .. } => phases.get(index).cloned(),
            RoadSet::Measured(_) => None,
        }
    }

    /// Realisation `index` (None past the end): built from its phases for a harmonic road.
    pub fn profile(&self, index: usize) -> Option<Cow<'_, RoadProfile>> {
        match self {
            RoadSet::Random { psd, harmonics, .. } | RoadSet::Phases { psd, harmonics, .. } => {
                let phases = self.phases(index)?;
                Some(Cow::Owned(RoadProfile::from_harmonics(
                    psd, harmonics, &phases,
                )))
            }
            RoadSet::Measured(p) => (index == 0).then_some(Cow::Borrowed(p)),
        }
    }

    /// Realisations `first..first + count` (in parallel), clamped to the set.
    pub fn profiles(&self, first: usize, count: usize) -> Vec<RoadProfile> {
        use rayon::prelude::*;
        (first..(first + count).min(self.len()))
            .into_par_iter()
            .filter_map(|i| self.profile(i).map(Cow::into_owned))
            .collect()
    }

    /// The shortest realisation, m (infinite for harmonic roads, which are periodic).
    pub fn length(&self) -> f64 {
        match self {
            RoadSet::Measured(p) => p.length(),
            _ => f64::INFINITY,
        }
    }
}

/// Parses one CSV field as a finite number.
fn number(path: &Path, line: usize, field: &str, what: &str) -> Result<f64> {
    match field.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(parse_error(
            path,
            line,
            format!("{what} '{}' is not a finite number", field.trim()),
        )),
    }
}

/// Data lines of a CSV file (1-based line number, fields); blank lines and lines starting with
/// '#' are skipped, and a first line with no number in it is taken as a header (a first row
/// with a typo among numbers is data, and is reported).
fn csv_rows(text: &str) -> Vec<(usize, Vec<String>)> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .comment(Some(b'#'))
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let mut rows: Vec<(usize, Vec<String>)> = reader
        .records()
        // A record the reader cannot split (invalid UTF-8) has no fields to parse.
        .filter_map(|r| r.ok())
        .filter(|r| !(r.len() == 1 && r[0].is_empty()))
        .map(|r| {
            let line = r.position().map_or(0, |p| p.line() as usize);
            (line, r.iter().map(String::from).collect())
        })
        .collect();
    let header = rows
        .first()
        .is_some_and(|(_, f)| f.iter().all(|v| v.trim().parse::<f64>().is_err()));
    if header {
        rows.remove(0);
    }
    rows
}

/// Reads a phase file: one realisation per row, one phase (radians) per harmonic.
pub fn read_phases(path: &Path) -> Result<Vec<Vec<f64>>> {
    let text = read_text(path)?;
    let mut out: Vec<Vec<f64>> = Vec::new();
    for (line, fields) in csv_rows(&text) {
        if let Some(first) = out.first() {
            if fields.len() != first.len() {
                return Err(parse_error(
                    path,
                    line,
                    format!(
                        "{} phases, but the first row has {} (rows must not be ragged)",
                        fields.len(),
                        first.len()
                    ),
                ));
            }
        }
        let row = fields
            .iter()
            .map(|f| number(path, line, f, "phase"))
            .collect::<Result<Vec<_>>>()?;
        out.push(row);
    }
    if out.is_empty() {
        return Err(parse_error(
            path,
            1,
            "no phases found (file is empty)".into(),
        ));
    }
    Ok(out)
}

/// Reads a measured profile: columns x_m, z_m, or t_s, x_m, z_m (what `suspgpu road` writes);
/// x strictly increasing, spacing at most 5 cm.
pub fn read_profile(path: &Path) -> Result<RoadProfile> {
    let text = read_text(path)?;
    let rows = csv_rows(&text);
    // The first row fixes the layout: x and z are the last two columns.
    let columns = rows.first().map_or(2, |(_, f)| f.len());
    let mut points: Vec<(f64, f64)> = Vec::new();
    for (line, fields) in rows {
        if fields.len() != columns || !(2..=3).contains(&columns) {
            return Err(parse_error(
                path,
                line,
                format!(
                    "expected 2 columns x_m,z_m or 3 columns t_s,x_m,z_m (as `suspgpu road` writes) in every row, found {}",
                    fields.len()
                ),
            ));
        }
        let fields = &fields[columns - 2..];
        let x = number(path, line, &fields[0], "x_m")?;
        let z = number(path, line, &fields[1], "z_m")?;
        if let Some(&(xp, _)) = points.last() {
            let gap = x - xp;
            if gap <= 0.0 || gap > 0.05 {
                return Err(parse_error(
                    path,
                    line,
                    format!(
                        "x_m = {x} is {gap} m after the previous point; x must increase in steps of at most 0.05 m"
                    ),
                ));
            }
        }
        points.push((x, z));
    }
    if points.len() < 2 {
        return Err(parse_error(
            path,
            1,
            format!("a profile needs at least 2 points, found {}", points.len()),
        ));
    }
    RoadProfile::from_measured(&points)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A random set builds realisation i when read, as the same phases given row by row
    /// build it; a window past the end is clamped, and no profile exists past the end.
    #[test]
    fn random_roads_built_when_read_equal_their_phases_given() {
        let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::B);
        let h = Harmonics {
            count: 40,
            ..Harmonics::default()
        };
        let set = RoadSet::random(&psd, &h, 5, 9).unwrap();
        let phases: Vec<Vec<f64>> = (0..5).map(|i| random_phases(9, i, 40)).collect();
        let given = RoadSet::from_phases(&psd, &h, phases);
        let window = set.profiles(3, 10);
        assert_eq!(window.len(), 2);
        assert_eq!(window, given.profiles(3, 2));
        let z = window[1].at(12.3);
        assert!(z.is_finite() && z != 0.0);
        assert_eq!(z, given.profile(4).unwrap().at(12.3));
        assert!(set.profile(5).is_none() && set.phases(5).is_none());
    }
}
