//! The study's figures as SVG.
//!
//! Each figure is first built as plain data ([`Figure`]: panels of series, bands and error bars,
//! with the quantities and units of the axes) by a pure function of the study output or of the
//! road model, then drawn by [`render`]. Every number drawn comes from the study output or from
//! the road model; the tests check the data of a figure against the model, and the SVG against
//! the data.
//!
//! | file | what | paper |
//! | --- | --- | --- |
//! | road_profiles.svg | z_r(t) of one realisation of class A and class C at 10 m/s | Fig. 2 |
//! | road_psd.svg | periodogram of the study's realisations against the target PSD | |
//! | ks_opt.svg | optimal k_s vs speed, linear dashed, MR solid, 95 % interval shaded (the half car: k_f and k_r) | Fig. 3 |
//! | ride_frequency_ratio.svg | the half car: f_r/f_f of the optimum vs speed beside Olley's flat-ride band | |
//! | wheelbase_filter.svg | the half car: the heave and pitch gains of the wheelbase delay at three speeds | |
//! | j_linear.svg, j_mr.svg | per objective: J at the optimum and at the classic k_s vs speed, ± 1 s.e., and the gain in %, ± 1 paired s.e. | Fig. 4, 5 |
//! | j1_j2_mr.svg | the same for J1 of the comfort run and J2 of the tyre run, MR model | Fig. 6 |
//! | pareto_linear.svg, pareto_mr.svg | `--objective pareto`: one front per speed, the weighted optimum and the classic design marked | |
//! | convergence.svg | best and mean J per generation over the final best, log axis, one line per speed, one panel per run | |
//! | laws_j_mr.svg | several `--control` laws: per objective, J* per law ± 1 s.e., and each law's gain over the best passive design ± 1 paired s.e. | |
//! | force_velocity.svg | several laws: the damper force F against ẋ over the last 2 s of road 0 at the middle speed, best passive design and best law | |

mod axis;
mod data;
mod half_car;
mod laws;
mod pareto;
mod render;
mod road;
mod study;

pub use data::{color_hex, Axis, Band, Figure, Panel, Rendered, Rgb, Series, Stroke};
pub use half_car::{olley_figure, wheelbase_filter_figure};
pub use laws::{force_velocity_figure, laws_j_figure};
pub use pareto::pareto_figures;
pub use render::{render, write_figures};
pub use road::{
    profile_series, psd_panel, road_export_figure, road_profiles_figure, road_psd_figure,
    PAPER_FIG2_CLASSES, PAPER_FIG2_SPEED,
};
pub use study::{convergence_figure, j1_j2_figure, j_figure, ks_opt_figure, study_figures};
