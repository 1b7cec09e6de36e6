//! Axis ranges, ticks and tick labels for any data. plotters' own key-point search loops
//! without end where a span overflows (values near 1e308) or underflows (near 1e-308), so the
//! range and its ticks are computed here in bounded steps, and plotters only ever sees plot
//! units of order one with the ticks given.

/// The most ticks an axis gets, whatever the data.
const MAX_TICKS: usize = 24;

/// One axis as drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Scale {
    log: bool,
    /// Plot units are coordinates / `unit` (a coordinate is the value, or log10 of it on a log
    /// axis); a power of ten, normal and finite.
    unit: f64,
    /// The drawn interval, plot units: finite, lo < hi.
    pub lo: f64,
    pub hi: f64,
    /// Tick positions (plot units, ascending, in [lo, hi]) and their labels.
    pub ticks: Vec<(f64, String)>,
    /// The power of ten the tick labels of a linear axis are in, where plain numbers would be
    /// too long (values from 1e6 or below 1e-3).
    pub factor: Option<i32>,
}

impl Scale {
    /// The axis through `values` with about `target` ticks (the ones it cannot show, not finite
    /// or ≤ 0 on a log axis, are skipped); None when no value is left.
    pub fn fit(values: impl Iterator<Item = f64>, log: bool, target: usize) -> Option<Scale> {
        let (lo, hi) = values
            .filter_map(|v| coordinate(v, log))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                (a.min(c), b.max(c))
            });
        if lo > hi {
            return None;
        }
        let exp = if log {
            0
        } else {
            decade(lo.abs().max(hi.abs()))
        };
        let unit = 10f64.powi(exp);
        let (lo, hi) = padded(lo / unit, hi / unit, log);
        let factor = (!log && !plain(exp)).then_some(exp);
        let ticks = if log {
            log_ticks(lo, hi, target)
        } else {
            // Labels in units of 10^exp where a factor is shown, else of the value itself.
            let shown = if factor.is_some() { 0 } else { exp };
            let (at, step) = linear_ticks(lo, hi, target);
            at.into_iter()
                .map(|u| (u, number(u, shown, step, false)))
                .collect()
        };
        Some(Scale {
            log,
            unit,
            lo,
            hi,
            ticks,
            factor,
        })
    }

    /// Plot units of a data value; None where the axis cannot show it.
    pub fn to_plot(&self, v: f64) -> Option<f64> {
        coordinate(v, self.log).map(|c| c / self.unit)
    }

    /// The label of the tick at `u` (plot units), as plotters hands the tick back.
    pub fn label(&self, u: f64) -> String {
        self.ticks
            .iter()
            .find(|t| t.0 == u)
            .map_or_else(String::new, |t| t.1.clone())
    }
}

fn coordinate(v: f64, log: bool) -> Option<f64> {
    match log {
        true => (v.is_finite() && v > 0.0).then(|| v.log10()),
        false => v.is_finite().then_some(v),
    }
}

/// The decade of `m` ≥ 0 (0 for 0), kept where 10^decade is a normal finite number.
fn decade(m: f64) -> i32 {
    if m == 0.0 {
        return 0;
    }
    (m.log10().floor() as i32).clamp(-307, 308)
}

/// [lo, hi] padded by 4 % each side; a range too narrow to show (one value, or values equal
/// to 1e-9) becomes one of ±5 % about its centre (±1 about 0; half a decade on a log axis).
fn padded(lo: f64, hi: f64, log: bool) -> (f64, f64) {
    let span = hi - lo;
    if span > 1e-9 * lo.abs().max(hi.abs()) {
        return (lo - 0.04 * span, hi + 0.04 * span);
    }
    let c = 0.5 * (lo + hi);
    let half = match (log, c == 0.0) {
        (true, _) => 0.5,
        (false, true) => 1.0,
        (false, false) => 0.05 * c.abs(),
    };
    (c - half, c + half)
}

/// 1, 2 or 5 times a power of ten, the one nearest `x` > 0 (Heckbert's thresholds), so that
/// an axis gets between 2/3 and 3/2 of the ticks it asks for.
fn nice(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    let f = x / p;
    let m = [(1.5, 1.0), (3.0, 2.0), (7.0, 5.0)]
        .into_iter()
        .find(|&(limit, _)| f < limit)
        .map_or(10.0, |(_, m)| m);
    m * p
}

/// Multiples of a nice step in [lo, hi], about `target` of them, and the step.
fn linear_ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, f64) {
    let step = nice((hi - lo) / target.max(1) as f64);
    let first = (lo / step).ceil();
    let ticks = (0..MAX_TICKS)
        .map(|k| (first + k as f64) * step)
        .take_while(|&t| t <= hi)
        .collect();
    (ticks, step)
}

/// Whether numbers of the decade `e` read well written out.
fn plain(e: i32) -> bool {
    (-3..6).contains(&e)
}

/// Ticks of a log axis over the decades [lo, hi]: powers of ten over two decades or more,
/// else 1, 2, 5 × 10^k where that gives three, else evenly spaced values.
fn log_ticks(lo: f64, hi: f64, target: usize) -> Vec<(f64, String)> {
    if hi - lo >= 2.0 {
        let step = nice((hi - lo) / target.max(1) as f64).max(1.0);
        let first = (lo / step).ceil();
        return (0..MAX_TICKS)
            .map(|k| (first + k as f64) * step)
            .take_while(|&c| c <= hi)
            .map(|c| (c, power_of_ten(c)))
            .collect();
    }
    let k0 = lo.floor();
    let sci = !(plain(k0 as i32) && plain(hi.floor() as i32));
    let ones: Vec<(f64, String)> = (0..4)
        .flat_map(|k| [1.0, 2.0, 5.0].map(|m: f64| (m, k0 + k as f64)))
        .map(|(m, k)| (m.log10() + k, number(m, k as i32, 1.0, sci)))
        .filter(|t| (lo..=hi).contains(&t.0))
        .collect();
    if ones.len() >= 3 {
        return ones;
    }
    // Less than a decade: even steps of the mantissa 10^(c - k0) in [1, 100).
    let (at, step) = linear_ticks(10f64.powf(lo - k0), 10f64.powf(hi - k0), target);
    at.into_iter()
        .map(|w| (w.log10() + k0, number(w, k0 as i32, step, sci)))
        .collect()
}

/// "10⁻⁶" for the whole number `k`.
pub fn power_of_ten(k: f64) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let k = k.round() as i64;
    let digits = k.unsigned_abs().to_string();
    let sign = if k < 0 { "⁻" } else { "" };
    let sup: String = digits
        .bytes()
        .map(|d| DIGITS[usize::from(d - b'0')])
        .collect();
    format!("10{sign}{sup}")
}

/// The value `u` × 10^`exp` with the decimals that tell ticks `step` apart (both in units of
/// 10^`exp`), written out or as m e E (`sci`), the latter never through a product that could
/// overflow or underflow.
fn number(u: f64, exp: i32, step: f64, sci: bool) -> String {
    if u == 0.0 {
        return "0".into();
    }
    let last = step.log10().floor() as i32 + exp;
    if !sci {
        let decimals = (-last).max(0) as usize;
        return format!("{:.decimals$}", u * 10f64.powi(exp));
    }
    let k = u.abs().log10().floor() as i32;
    let mut e = k + exp;
    let digits = (e - last).max(0) as usize;
    let mut m = u / 10f64.powi(k);
    if format!("{:.digits$}", m.abs()).starts_with("10") {
        m /= 10.0;
        e += 1;
    }
    format!("{m:.digits$}e{e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(s: &Scale) -> Vec<&str> {
        s.ticks.iter().map(|t| t.1.as_str()).collect()
    }

    #[test]
    fn plain_data_gets_plain_ticks() {
        let s = Scale::fit([10.0, 40.0].into_iter(), false, 8).unwrap();
        assert_eq!(labels(&s), ["10", "15", "20", "25", "30", "35", "40"]);
        let s = Scale::fit([0.0, 0.25].into_iter(), false, 5).unwrap();
        assert_eq!(labels(&s), ["0", "0.05", "0.10", "0.15", "0.20", "0.25"]);
        let s = Scale::fit([3e4, 1.2e6].into_iter(), false, 5).unwrap();
        assert_eq!(labels(&s), ["0", "0.2", "0.4", "0.6", "0.8", "1.0", "1.2"]);
        assert_eq!(s.factor, Some(6));
        let s = Scale::fit([2e-6, 3e-6].into_iter(), false, 5).unwrap();
        assert_eq!(labels(&s), ["2.0", "2.2", "2.4", "2.6", "2.8", "3.0"]);
        assert_eq!(s.factor, Some(-6));
    }

    #[test]
    fn log_axes_tick_decades_or_mantissas() {
        let s = Scale::fit([1e-6, 1e-2].into_iter(), true, 6).unwrap();
        assert_eq!(labels(&s), ["10⁻⁶", "10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²"]);
        let s = Scale::fit([0.1, 2.0].into_iter(), true, 6).unwrap();
        assert_eq!(labels(&s), ["0.1", "0.2", "0.5", "1", "2"]);
        let s = Scale::fit([300.0, 800.0].into_iter(), true, 6).unwrap();
        assert_eq!(labels(&s), ["300", "400", "500", "600", "700", "800"]);
    }

    #[test]
    fn extreme_and_degenerate_data_get_a_finite_range_with_ticks() {
        let max = f64::MAX;
        let tiny = f64::MIN_POSITIVE;
        let sets: &[&[f64]] = &[
            &[1.0],
            &[0.0],
            &[-7.0, -7.0],
            &[1e308],
            &[max],
            &[-max, max],
            &[1e308, -1e308, 370.0],
            &[1.7e308, 370.0],
            &[1e-308],
            &[5e-324],
            &[tiny, 2.0 * tiny],
            &[0.0, 5e-324],
            &[1.0, 1.0 + 1e-15],
            &[f64::NAN, 3.0, f64::INFINITY, f64::NEG_INFINITY],
        ];
        for &values in sets {
            for log in [false, true] {
                let Some(s) = Scale::fit(values.iter().copied(), log, 7) else {
                    assert!(log && values.iter().all(|v| !(*v > 0.0 && v.is_finite())));
                    continue;
                };
                assert!(
                    s.lo.is_finite() && s.hi.is_finite() && s.lo < s.hi,
                    "{values:?}"
                );
                assert!(
                    s.lo.abs().max(s.hi.abs()) < 1e3,
                    "{values:?}: plot units of order one"
                );
                assert!(!s.ticks.is_empty(), "{values:?} log {log}");
                for (u, text) in &s.ticks {
                    assert!((s.lo..=s.hi).contains(u), "{values:?}");
                    assert!(!text.is_empty() && !text.contains("inf") && !text.contains("NaN"));
                }
                for v in values.iter().filter_map(|&v| s.to_plot(v)) {
                    assert!((s.lo..=s.hi).contains(&v), "{values:?}: {v}");
                }
            }
        }
        let s = Scale::fit([max].into_iter(), false, 7).unwrap();
        assert_eq!(s.factor, Some(308));
        assert!(s.ticks.iter().any(|t| t.1 == "1.80"), "{:?}", s.ticks);
        let s = Scale::fit([1e-7, 3e-7].into_iter(), true, 6).unwrap();
        assert_eq!(
            labels(&s),
            ["1.0e-7", "1.5e-7", "2.0e-7", "2.5e-7", "3.0e-7"]
        );
    }

    #[test]
    fn powers_of_ten_in_superscript() {
        assert_eq!(power_of_ten(-12.0), "10⁻¹²");
        assert_eq!(power_of_ten(0.0), "10⁰");
        assert_eq!(power_of_ten(308.0), "10³⁰⁸");
    }
}
