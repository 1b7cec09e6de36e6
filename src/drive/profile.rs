//! The speed of a drive over time: piecewise linear through knots, from a CSV file or a ramp.

use crate::error::{num, parse_error, read_bounded, Error, Result, MAX_SMALL_INPUT_BYTES};
use crate::model::MAX_SPEED;
use std::path::{Path, PathBuf};

/// One knot of a speed profile: time t (s, from the drive's start) and speed v (m/s).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
pub struct Knot {
    #[serde(rename = "t_s")]
    pub t: f64,
    #[serde(rename = "v_m_s")]
    pub v: f64,
}

/// How the car's speed changes during a drive.
#[derive(Clone, Debug, PartialEq)]
pub enum SpeedProfile {
    /// From `start` to `end` (m/s) at a constant acceleration over `duration` (s).
    Ramp { start: f64, end: f64, duration: f64 },
    /// Read from `path` (CSV t_s,v_m_s): piecewise linear through `knots`, time measured from
    /// the first row.
    Table { path: PathBuf, knots: Vec<Knot> },
}

/// Slowest speed of a drive, m/s.
const MIN_SPEED: f64 = 0.1;

/// Shortest drive, s.
const MIN_DURATION: f64 = 1.0;

/// What `--speed-profile` accepts, for error messages.
const ALLOWED: &str =
    "ramp:V0:V1:T (speeds > 0 m/s, duration > 0 s, e.g. ramp:10:40:60) or a CSV file t_s,v_m_s";

impl SpeedProfile {
    /// `ramp:V0:V1:T` or the path of a CSV file.
    pub fn parse(text: &str) -> Result<Self> {
        match text.strip_prefix("ramp:") {
            Some(rest) => Self::ramp(text, rest),
            None => Self::read(Path::new(text)),
        }?
        .checked(text)
    }

    /// Self, if every speed is one a car drives at and the drive lasts long enough to measure
    /// (`text` names the profile): slower than [`MIN_SPEED`] or shorter than [`MIN_DURATION`],
    /// the car barely leaves rest and J is 0 or its start-up alone.
    fn checked(self, text: &str) -> Result<Self> {
        let knots = self.knots();
        let duration = knots[knots.len() - 1].t;
        let bad = |why: String| Err(Error::invalid("speed profile", text, &why));
        if let Some(k) = knots.iter().find(|k| k.v < MIN_SPEED) {
            return bad(format!(
                "its speed {:e} m/s at t = {} s is below {MIN_SPEED} m/s: the car barely moves over the road",
                k.v, k.t
            ));
        }
        if let Some(k) = knots.iter().find(|k| k.v > MAX_SPEED) {
            return bad(format!(
                "its speed {:e} m/s at t = {} s is faster than any road vehicle: at most {MAX_SPEED} m/s",
                k.v, k.t
            ));
        }
        if duration < MIN_DURATION {
            return bad(format!(
                "it lasts {duration:e} s: a drive needs at least {MIN_DURATION} s (a period of the 1 Hz body mode) to measure J"
            ));
        }
        Ok(self)
    }

    fn ramp(text: &str, rest: &str) -> Result<Self> {
        let bad = || Error::invalid("speed profile", text, ALLOWED);
        let values = rest
            .split(':')
            .map(|s| {
                s.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite() && *v > 0.0)
            })
            .collect::<Option<Vec<f64>>>()
            .ok_or_else(bad)?;
        match values[..] {
            [start, end, duration] => Ok(SpeedProfile::Ramp {
                start,
                end,
                duration,
            }),
            _ => Err(bad()),
        }
    }

    /// Reads a CSV of knots t_s,v_m_s: t strictly increasing, v > 0, at least two rows.
    pub fn read(path: &Path) -> Result<Self> {
        let text = read_bounded(path, MAX_SMALL_INPUT_BYTES)?;
        let parse = |line: usize, message: String| parse_error(path, line, message);
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| parse(1, format!("no header t_s,v_m_s: {e}")))?
            .clone();
        let mut knots: Vec<Knot> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(1, |p| p.line() as usize);
                parse(line, format!("unreadable row: {e}"))
            })?;
            let line = record.position().map_or(1, |p| p.line() as usize);
            let knot: Knot = record
                .deserialize(Some(&headers))
                .map_err(|e| parse(line, format!("expected columns t_s,v_m_s of numbers: {e}")))?;
            if !(knot.t.is_finite() && knot.v.is_finite() && knot.v > 0.0) {
                return Err(parse(
                    line,
                    format!(
                        "t_s = {}, v_m_s = {}: need a finite time and a speed > 0 m/s",
                        num(knot.t),
                        num(knot.v)
                    ),
                ));
            }
            if let Some(prev) = knots.last() {
                if knot.t <= prev.t {
                    return Err(parse(
                        line,
                        format!(
                            "t_s = {} is not after the previous row's {}: time must increase strictly",
                            knot.t, prev.t
                        ),
                    ));
                }
            }
            knots.push(knot);
        }
        let Some(first) = knots.first().copied() else {
            return Err(parse(
                1,
                "no rows: need at least two knots t_s,v_m_s".into(),
            ));
        };
        if knots.len() < 2 {
            return Err(parse(
                2,
                "one row: need at least two knots t_s,v_m_s".into(),
            ));
        }
        for k in &mut knots {
            k.t -= first.t;
        }
        Ok(SpeedProfile::Table {
            path: path.to_path_buf(),
            knots,
        })
    }

    /// The knots, time from 0.
    pub fn knots(&self) -> Vec<Knot> {
        match self {
            SpeedProfile::Ramp {
                start,
                end,
                duration,
            } => vec![
                Knot { t: 0.0, v: *start },
                Knot {
                    t: *duration,
                    v: *end,
                },
            ],
            SpeedProfile::Table { knots, .. } => knots.clone(),
        }
    }

    /// What the command line called it.
    pub fn describe(&self) -> String {
        match self {
            SpeedProfile::Ramp {
                start,
                end,
                duration,
            } => format!("ramp {start} -> {end} m/s in {duration} s"),
            SpeedProfile::Table { path, knots } => {
                format!("{} ({} knots)", path.display(), knots.len())
            }
        }
    }
}

/// A speed profile ready to be read at any time: v(t) and the distance x(t) = ∫ v dt, both
/// extended at the first speed before t = 0 (the warm-up) and at the last after the end.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    knots: Vec<Knot>,
    /// Distance at each knot, m.
    distance: Vec<f64>,
}

impl Motion {
    pub fn new(profile: &SpeedProfile) -> Self {
        let knots = profile.knots();
        let mut distance = vec![0.0];
        for w in knots.windows(2) {
            let last = distance[distance.len() - 1];
            distance.push(last + 0.5 * (w[0].v + w[1].v) * (w[1].t - w[0].t));
        }
        Motion { knots, distance }
    }

    /// Duration of the profile, s.
    pub fn duration(&self) -> f64 {
        self.knots[self.knots.len() - 1].t
    }

    /// Speed at the start, m/s.
    pub fn start_speed(&self) -> f64 {
        self.knots[0].v
    }

    /// Lowest and highest speed, m/s (reached at knots: the profile is piecewise linear).
    pub fn speed_range(&self) -> [f64; 2] {
        let low = self.knots.iter().map(|k| k.v).fold(f64::INFINITY, f64::min);
        let high = self.knots.iter().map(|k| k.v).fold(0.0, f64::max);
        [low, high]
    }

    /// The knot interval holding t: (its first knot's index, time since that knot), clamped to
    /// the first and last interval.
    fn segment(&self, t: f64) -> (usize, f64) {
        let i = self
            .knots
            .partition_point(|k| k.t <= t)
            .saturating_sub(1)
            .min(self.knots.len() - 2);
        (i, t - self.knots[i].t)
    }

    /// Acceleration over the knot interval i, m/s².
    fn acceleration(&self, i: usize) -> f64 {
        let (a, b) = (self.knots[i], self.knots[i + 1]);
        (b.v - a.v) / (b.t - a.t)
    }

    /// v(t), m/s.
    pub fn speed(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration());
        let (i, s) = self.segment(t);
        self.knots[i].v + self.acceleration(i) * s
    }

    /// x(t) = ∫_0^t v dt, m: exact for the piecewise-linear v (negative before t = 0).
    pub fn distance(&self, t: f64) -> f64 {
        let end = self.duration();
        if t < 0.0 {
            return self.start_speed() * t;
        }
        if t > end {
            let last = self.knots[self.knots.len() - 1].v;
            return self.distance[self.distance.len() - 1] + last * (t - end);
        }
        let (i, s) = self.segment(t);
        self.distance[i] + s * (self.knots[i].v + 0.5 * self.acceleration(i) * s)
    }

    /// Total distance of the drive, m.
    pub fn total_distance(&self) -> f64 {
        self.distance[self.distance.len() - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_distance_is_the_closed_form() {
        let p = SpeedProfile::parse("ramp:10:40:60").unwrap();
        let m = Motion::new(&p);
        let a = 30.0 / 60.0;
        for i in 0..=600 {
            let t = i as f64 * 0.1;
            let exact = 10.0 * t + 0.5 * a * t * t;
            assert!(
                (m.distance(t) - exact).abs() <= 1e-12 * exact.max(1.0),
                "t {t}"
            );
            assert!((m.speed(t) - (10.0 + a * t)).abs() <= 1e-12 * 40.0);
        }
        assert_eq!(m.total_distance(), 1500.0);
        // Extended at the end speeds outside the profile.
        assert_eq!(m.distance(-2.0), -20.0);
        assert!((m.distance(61.0) - 1540.0).abs() < 1e-9);
    }

    #[test]
    fn table_distance_is_the_sum_of_trapezoids() {
        let knots = vec![
            Knot { t: 0.0, v: 20.0 },
            Knot { t: 10.0, v: 30.0 },
            Knot { t: 15.0, v: 10.0 },
        ];
        let m = Motion::new(&SpeedProfile::Table {
            path: "x.csv".into(),
            knots,
        });
        // 10 s averaging 25 m/s, then 5 s averaging 20 m/s.
        assert!((m.total_distance() - 350.0).abs() < 1e-12);
        // Midway through the second interval: 250 + 2.5 s at an average of 25 m/s.
        assert!((m.distance(12.5) - (250.0 + 2.5 * 25.0)).abs() < 1e-12);
        assert_eq!(m.speed_range(), [10.0, 30.0]);
    }

    #[test]
    fn bad_ramps_name_the_value() {
        for text in [
            "ramp:10:40",
            "ramp:0:40:60",
            "ramp:10:x:60",
            "ramp:10:40:60:1",
        ] {
            let e = SpeedProfile::parse(text).unwrap_err().to_string();
            assert!(e.contains(text) && e.contains("ramp:V0:V1:T"), "{e}");
        }
    }
}
