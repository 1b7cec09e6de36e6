//! The design space of a study: which [`Parameter`]s of a vehicle's design the optimiser varies,
//! at which axle, and within which bounds; and the design a study's items carry
//! ([`VehicleDesign`]).

use crate::error::Result;
use crate::model::half_car::Position;
use crate::model::{Design, HalfCarDesign, Parameter};
use crate::optim::Gene;
use serde::{Deserialize, Serialize};

/// A design parameter with its search bounds, in its physical unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignGene {
    #[serde(rename = "name")]
    pub parameter: Parameter,
    /// The half car's axle this gene sets (None: the quarter car's one corner).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axle: Option<Position>,
    pub low: f64,
    pub high: f64,
}

impl DesignGene {
    /// Checks the bounds as an optimiser's gene would.
    pub fn new(parameter: Parameter, [low, high]: [f64; 2]) -> Result<Self> {
        let g = DesignGene {
            parameter,
            axle: None,
            low,
            high,
        };
        g.gene().validate()?;
        Ok(g)
    }

    /// This gene at the half car's axle `axle`.
    pub fn at(self, axle: Position) -> Self {
        DesignGene {
            axle: Some(axle),
            ..self
        }
    }

    /// The gene's name: the parameter's (`ks`, `c`, `damper_scale`, ...) at the quarter car;
    /// at an axle k_f, k_r, c_f, c_r as an engineer writes them (`kf`, `cr`) and the others with
    /// the axle (`damper_scale_front`).
    pub fn name(&self) -> String {
        match (self.parameter, self.axle) {
            (p, None) => p.name().to_string(),
            (Parameter::Stiffness, Some(a)) => format!("k{}", initial(a)),
            (Parameter::Damping, Some(a)) => format!("c{}", initial(a)),
            (p, Some(a)) => format!("{}_{}", p.name(), a.name()),
        }
    }

    /// The gene's CSV column: [`Parameter::column`] with the parameter's name replaced by the
    /// gene's (`kf_n_per_m`, `damper_scale_rear`).
    pub fn column(&self) -> String {
        let p = self.parameter;
        format!("{}{}", self.name(), &p.column()[p.name().len()..])
    }

    /// The optimiser's view: bounds and a label.
    pub fn gene(&self) -> Gene {
        Gene {
            name: self.name(),
            low: self.low,
            high: self.high,
        }
    }

    /// This gene's bracket of ±`half_width` × its width around `centre`, within its bounds.
    pub fn around(&self, centre: f64, half_width: f64) -> Result<Self> {
        let half = half_width * (self.high - self.low);
        Ok(DesignGene {
            axle: self.axle,
            ..DesignGene::new(
                self.parameter,
                [
                    (centre - half).max(self.low),
                    (centre + half).min(self.high),
                ],
            )?
        })
    }

    /// Whether `value` sits on a bound (to 1e-6 of it).
    pub fn on_bound(&self, value: f64) -> bool {
        (value - self.low).abs() < 1e-6 * self.low || (value - self.high).abs() < 1e-6 * self.high
    }
}

/// `f` or `r`.
fn initial(axle: Position) -> char {
    match axle {
        Position::Front => 'f',
        Position::Rear => 'r',
    }
}

/// The optimiser's genes of a design space.
pub fn genes(space: &[DesignGene]) -> Vec<Gene> {
    space.iter().map(DesignGene::gene).collect()
}

/// The design of genome `x` on `base`: parameters outside the space keep their base values.
pub fn design_from(base: VehicleDesign, space: &[DesignGene], x: &[f64]) -> VehicleDesign {
    space.iter().zip(x).fold(base, |d, (g, &v)| d.with(g, v))
}

/// The design of one of a study's vehicles: the quarter car's one corner, or the half car's
/// two axles. In results.json it is the design itself (`{"ks": ...}` or `{"axles": [...]}`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum VehicleDesign {
    /// First: its `axles` key sets it apart (a quarter car's design has no such field).
    HalfCar(HalfCarDesign),
    QuarterCar(Design),
}

impl VehicleDesign {
    /// The designs of the vehicle's corners: the quarter car's one, or front then rear.
    pub fn corners(&self) -> &[Design] {
        match self {
            VehicleDesign::QuarterCar(d) => std::slice::from_ref(d),
            VehicleDesign::HalfCar(h) => &h.axles,
        }
    }

    /// The value `gene` sets (a half-car gene without an axle reads the front's).
    pub fn get(&self, gene: &DesignGene) -> f64 {
        let corner = gene.axle.map_or(0, Position::index);
        self.corners()[corner].get(gene.parameter)
    }

    /// This design with `gene` set to `value` (a half-car gene without an axle sets both).
    pub fn with(self, gene: &DesignGene, value: f64) -> Self {
        let p = gene.parameter;
        match self {
            VehicleDesign::QuarterCar(d) => VehicleDesign::QuarterCar(d.with(p, value)),
            VehicleDesign::HalfCar(mut h) => {
                for (i, d) in h.axles.iter_mut().enumerate() {
                    if gene.axle.is_none_or(|a| a.index() == i) {
                        *d = d.with(p, value);
                    }
                }
                VehicleDesign::HalfCar(h)
            }
        }
    }

    /// The quarter car's design, None for another vehicle.
    pub fn quarter_car(&self) -> Option<&Design> {
        match self {
            VehicleDesign::QuarterCar(d) => Some(d),
            VehicleDesign::HalfCar(_) => None,
        }
    }

    /// The half car's design, None for another vehicle.
    pub fn half_car(&self) -> Option<&HalfCarDesign> {
        match self {
            VehicleDesign::HalfCar(h) => Some(h),
            VehicleDesign::QuarterCar(_) => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axle_gene_is_named_and_set_at_its_axle() {
        let ks = DesignGene::new(Parameter::Stiffness, [5e3, 5e4]).unwrap();
        let scale = DesignGene::new(Parameter::DamperScale, [0.5, 2.0]).unwrap();
        assert_eq!((ks.name(), ks.column()), ("ks".into(), "ks_n_per_m".into()));
        let kr = ks.at(Position::Rear);
        assert_eq!((kr.name(), kr.column()), ("kr".into(), "kr_n_per_m".into()));
        let cf = DesignGene::new(Parameter::Damping, [1e2, 1e4]).unwrap();
        assert_eq!(cf.at(Position::Front).column(), "cf_ns_per_m");
        let front = scale.at(Position::Front);
        assert_eq!(front.column(), "damper_scale_front");
        let gain = DesignGene::new(Parameter::ControlGain, [0.0, 1e2]).unwrap();
        assert_eq!(
            gain.at(Position::Rear).column(),
            "control_gain_rear_v_s_per_m"
        );
        let d = VehicleDesign::HalfCar(HalfCarDesign::default()).with(&kr, 2e4);
        assert_eq!(d.get(&kr), 2e4);
        assert_eq!(d.get(&ks.at(Position::Front)), Design::default().ks);
        let both = d.with(&scale, 1.5);
        assert!(both.corners().iter().all(|c| c.damper_scale == 1.5));
    }

    /// results.json keeps a quarter car's design as it was, and reads either vehicle's back.
    #[test]
    fn a_design_reads_back_as_its_vehicle() {
        for d in [
            VehicleDesign::QuarterCar(Design::default()),
            VehicleDesign::HalfCar(HalfCarDesign::default()),
        ] {
            let text = serde_json::to_string(&d).unwrap();
            assert_eq!(serde_json::from_str::<VehicleDesign>(&text).unwrap(), d);
        }
        let quarter = serde_json::to_value(VehicleDesign::QuarterCar(Design::default())).unwrap();
        assert_eq!(quarter, serde_json::to_value(Design::default()).unwrap());
    }
}
