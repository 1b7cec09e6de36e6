//! Brent's bounded minimiser for one gene: golden section with parabolic steps (Forsythe, Malcolm
//! & Moler's `fmin`, the method of MATLAB's `fminbnd`), as an ask/tell state machine that asks one
//! point at a time. It suits J(k_s), which is unimodal on the stiffness interval.
//!
//! Like `fminbnd` it never evaluates a bound while searching; when it converges against a bound
//! that never moved, it asks that bound once more, so a minimum on a bound is reported exactly.
//!
//! It searches on the cost alone; its best is the best point told by [`Fitness`]'s order, so
//! under constraints it reports the best feasible (or least violating) point it saw, which
//! without constraints is the bracket's best point.

use super::{
    check_told, mean_finite, minimize, validate_genes, AskTell, Fitness, Gene, GenerationRecord,
    Minimizer,
};
use crate::error::{positive, Error, Result};
use serde::{Deserialize, Serialize};

/// (3 - √5) / 2: the golden-section fraction.
const GOLDEN: f64 = 0.381_966_011_250_105_1;
/// √ε for f64 (2^-26): the relative resolution below which x steps are meaningless.
const SQRT_EPS: f64 = 1.490_116_119_384_765_6e-8;
/// Default x tolerance, as a fraction of the interval width.
const RELATIVE_XTOL: f64 = 1e-4;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrentConfig {
    /// Absolute x tolerance, in the gene's units; `None`: 1e-4 × the interval width.
    pub xtol: Option<f64>,
    /// Points asked after the first, at most (a bound check at the end comes on top).
    pub max_iterations: usize,
}

impl Default for BrentConfig {
    fn default() -> Self {
        BrentConfig {
            xtol: None,
            max_iterations: 100,
        }
    }
}

impl BrentConfig {
    pub fn validate(&self) -> Result<()> {
        if let Some(xtol) = self.xtol {
            positive("Brent xtol", xtol, "(gene units)")?;
        }
        if self.max_iterations == 0 {
            return Err(Error::invalid("Brent max_iterations", 0, "must be >= 1"));
        }
        Ok(())
    }
}

/// `fmin`'s state: the interval [a, b] holding the minimum, the best point x, the second best w,
/// the previous w (v), and the last two steps d and e.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bracket {
    a: f64,
    b: f64,
    x: f64,
    fx: f64,
    w: f64,
    fw: f64,
    v: f64,
    fv: f64,
    d: f64,
    e: f64,
    xtol: f64,
}

impl Bracket {
    fn new(a: f64, b: f64, x: f64, fx: f64, xtol: f64) -> Self {
        Bracket {
            a,
            b,
            x,
            fx,
            w: x,
            fw: fx,
            v: x,
            fv: fx,
            d: 0.0,
            e: 0.0,
            xtol,
        }
    }

    /// Smallest step taken: the x tolerance (a third, as `fmin`), or √ε relative to x.
    fn tol1(&self) -> f64 {
        SQRT_EPS * self.x.abs() + self.xtol / 3.0
    }

    fn midpoint(&self) -> f64 {
        0.5 * (self.a + self.b)
    }

    /// Both ends of the interval are within 2 tol1 of x.
    fn converged(&self) -> bool {
        (self.x - self.midpoint()).abs() <= 2.0 * self.tol1() - 0.5 * (self.b - self.a)
    }

    /// The next point to ask, and the bracket with its step history moved on.
    fn propose(&self) -> (f64, Bracket) {
        let tol1 = self.tol1();
        let mut next = *self;
        match self.parabolic_step(tol1) {
            Some(d) => {
                next.e = self.d;
                next.d = d;
            }
            None => {
                next.e = if self.x >= self.midpoint() {
                    self.a - self.x
                } else {
                    self.b - self.x
                };
                next.d = GOLDEN * next.e;
            }
        }
        (self.x + sign(next.d) * next.d.abs().max(tol1), next)
    }

    /// The step to the vertex of the parabola through x, w, v, if it is trusted: smaller than half
    /// the step before last, inside the interval, and not within 2 tol1 of its ends. Non-finite
    /// costs make every comparison false, so the search falls back to golden section.
    fn parabolic_step(&self, tol1: f64) -> Option<f64> {
        if self.e.abs() <= tol1 {
            return None;
        }
        let r = (self.x - self.w) * (self.fx - self.fv);
        let q = (self.x - self.v) * (self.fx - self.fw);
        let p = (self.x - self.v) * q - (self.x - self.w) * r;
        let q = 2.0 * (q - r);
        let p = if q > 0.0 { -p } else { p };
        let q = q.abs();
        let trusted = p.abs() < (0.5 * q * self.e).abs()
            && p > q * (self.a - self.x)
            && p < q * (self.b - self.x);
        if !trusted {
            return None;
        }
        let u = self.x + p / q;
        if u - self.a < 2.0 * tol1 || self.b - u < 2.0 * tol1 {
            Some(tol1 * sign(self.midpoint() - self.x))
        } else {
            Some(p / q)
        }
    }

    /// The bracket after u has cost fu.
    fn update(mut self, u: f64, fu: f64) -> Bracket {
        if fu <= self.fx {
            if u >= self.x {
                self.a = self.x;
            } else {
                self.b = self.x;
            }
            (self.v, self.fv) = (self.w, self.fw);
            (self.w, self.fw) = (self.x, self.fx);
            (self.x, self.fx) = (u, fu);
        } else {
            if u < self.x {
                self.a = u;
            } else {
                self.b = u;
            }
            if fu <= self.fw || self.w == self.x {
                (self.v, self.fv) = (self.w, self.fw);
                (self.w, self.fw) = (u, fu);
            } else if fu <= self.fv || self.v == self.x || self.v == self.w {
                (self.v, self.fv) = (u, fu);
            }
        }
        self
    }

    /// The bound worth asking at the end: one the interval never moved from, within 2 tol1 of x.
    fn bound_to_check(&self, low: f64, high: f64) -> Option<f64> {
        let reach = 2.0 * self.tol1();
        if self.a == low && self.x - low <= reach {
            Some(low)
        } else if self.b == high && high - self.x <= reach {
            Some(high)
        } else {
            None
        }
    }
}

/// `fmin`'s sign, with sign(0) = +1.
fn sign(x: f64) -> f64 {
    if x < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// The point to ask next, with what it is for.
#[derive(Clone, Copy, Debug)]
enum Next {
    /// The first point, at the golden section of the interval.
    First(f64),
    /// A search step, with the bracket as it stands once the step is taken.
    Step(f64, Bracket),
    /// The bound the search converged against.
    Bound(f64),
}

impl Next {
    /// The point asked.
    fn point(self) -> f64 {
        match self {
            Next::First(u) | Next::Step(u, _) | Next::Bound(u) => u,
        }
    }
}

/// Brent's method as an ask/tell state machine over one gene.
#[derive(Clone, Debug)]
pub struct Brent {
    gene: Gene,
    /// Absolute x tolerance.
    xtol: f64,
    max_iterations: usize,
    /// `None` until the first cost is told.
    bracket: Option<Bracket>,
    /// `None` when done.
    next: Option<Next>,
    asked: bool,
    /// The best point told, by fitness (a tie goes to the later point, as the bracket's does).
    best: Option<(f64, Fitness)>,
    history: Vec<GenerationRecord>,
}

impl Brent {
    /// Needs exactly one gene.
    pub fn new(genes: &[Gene], config: &BrentConfig) -> Result<Self> {
        validate_genes(genes)?;
        config.validate()?;
        let [gene] = genes else {
            return Err(Error::invalid(
                "Brent genes",
                genes.len(),
                "Brent's method takes exactly one gene (use the GA for more)",
            ));
        };
        Ok(Brent {
            gene: gene.clone(),
            xtol: config.xtol.unwrap_or(RELATIVE_XTOL * gene.width()),
            max_iterations: config.max_iterations,
            bracket: None,
            next: Some(Next::First(first_point(gene))),
            asked: false,
            best: None,
            history: Vec::new(),
        })
    }

    /// The bracket once `next` has cost `fu`.
    fn advance(&self, next: Next, fu: f64) -> Bracket {
        match (next, self.bracket) {
            (Next::Step(u, proposed), _) => proposed.update(u, fu),
            (Next::Bound(u), Some(bracket)) if fu <= bracket.fx => Bracket {
                x: u,
                fx: fu,
                ..bracket
            },
            (Next::Bound(_), Some(bracket)) => bracket,
            (Next::First(u), _) | (Next::Bound(u), None) => {
                Bracket::new(self.gene.low, self.gene.high, u, fu, self.xtol)
            }
        }
    }

    /// What to ask after `told`: a search step until converged or out of iterations, then
    /// possibly a bound, then nothing.
    fn after(&self, told: Next, bracket: &Bracket) -> Option<Next> {
        let iterations = self.history.len() - 1;
        match told {
            Next::Bound(_) => None,
            _ if bracket.converged() || iterations >= self.max_iterations => bracket
                .bound_to_check(self.gene.low, self.gene.high)
                .map(Next::Bound),
            _ => {
                let (u, proposed) = bracket.propose();
                Some(Next::Step(u, proposed))
            }
        }
    }
}

fn first_point(gene: &Gene) -> f64 {
    gene.low + GOLDEN * gene.width()
}

impl AskTell for Brent {
    type Told = Fitness;

    fn ask(&mut self) -> Vec<Vec<f64>> {
        let Some(next) = self.next else {
            return Vec::new();
        };
        self.asked = true;
        vec![vec![next.point()]]
    }

    fn tell(&mut self, fitness: &[Fitness]) -> Result<()> {
        let Some(told) = self.next.filter(|_| self.asked) else {
            return check_told(None, fitness.len());
        };
        check_told(Some(1), fitness.len())?;
        let fu = fitness[0].cost;
        if self.best.is_none_or(|(_, best)| fitness[0] <= best) {
            self.best = Some((told.point(), fitness[0]));
        }
        let bracket = self.advance(told, fu);
        self.asked = false;
        self.bracket = Some(bracket);
        self.history.push(GenerationRecord {
            generation: self.history.len(),
            best: bracket.fx,
            mean: mean_finite(std::iter::once(fu)),
            evaluations: self.history.len() + 1,
        });
        self.next = self.after(told, &bracket);
        Ok(())
    }

    fn is_done(&self) -> bool {
        self.next.is_none()
    }

    fn generation(&self) -> usize {
        self.history.len()
    }

    /// One cost per generation.
    fn evaluations(&self) -> usize {
        self.history.len()
    }

    fn lowest(&self) -> f64 {
        self.best().1.cost
    }
}

impl Minimizer for Brent {
    fn best(&self) -> (Vec<f64>, Fitness) {
        match self.best {
            Some((x, fitness)) => (vec![x], fitness),
            None => (vec![first_point(&self.gene)], Fitness::FAILED),
        }
    }

    fn history(&self) -> &[GenerationRecord] {
        &self.history
    }
}

/// Minimises `f` on [low, high] to the absolute x tolerance `xtol`: the ask/tell [`Brent`] under
/// [`minimize`]. Returns (x, f(x), evaluations).
pub fn brent_min(
    mut f: impl FnMut(f64) -> f64,
    low: f64,
    high: f64,
    xtol: f64,
) -> Result<(f64, f64, usize)> {
    let config = BrentConfig {
        xtol: Some(xtol),
        ..BrentConfig::default()
    };
    let mut brent = Brent::new(&[Gene::new("x", low, high)?], &config)?;
    let (x, fx) = minimize(&mut brent, |asked| {
        asked.iter().map(|g| f(g[0])).collect::<Vec<f64>>()
    })?;
    Ok((x[0], fx.cost, brent.evaluations()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parabola_bracket() -> Bracket {
        let f = |x: f64| (x - 0.3) * (x - 0.3);
        let mut bracket = Bracket::new(0.0, 1.0, GOLDEN, f(GOLDEN), 1e-6);
        for _ in 0..2 {
            let (u, proposed) = bracket.propose();
            bracket = proposed.update(u, f(u));
        }
        bracket
    }

    /// Three points of an exact parabola put the next step on its vertex.
    #[test]
    fn parabolic_step_lands_on_the_vertex_of_a_parabola() {
        let (u, _) = parabola_bracket().propose();
        assert!((u - 0.3).abs() < 1e-12, "{u}");
    }

    #[test]
    fn failed_costs_fall_back_to_golden_section() {
        let mut bracket = parabola_bracket();
        bracket.fw = f64::INFINITY;
        assert_eq!(bracket.parabolic_step(bracket.tol1()), None);
    }

    #[test]
    fn only_an_unmoved_bound_near_x_is_checked() {
        let near_low = Bracket::new(0.0, 1e-6, 5e-7, 1.0, 1e-6);
        assert_eq!(near_low.bound_to_check(0.0, 1.0), Some(0.0));
        let moved = Bracket {
            a: 1e-7,
            ..near_low
        };
        assert_eq!(moved.bound_to_check(0.0, 1.0), None);
        let interior = Bracket::new(0.4, 0.6, 0.5, 1.0, 1e-6);
        assert_eq!(interior.bound_to_check(0.0, 1.0), None);
    }
}
