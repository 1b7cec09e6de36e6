//! What the tool writes: tables on stdout, and (for studies) files.

pub mod checkpoint;
pub mod figures;
pub mod files;
pub mod folder;
pub mod progress;
pub mod report;
pub mod table;

use crate::config::Config;

/// Comments written above each table of the default configuration.
const SECTION_NOTES: &[(&str, &str)] = &[
    ("[vehicle]", "Quarter car, SI units: masses kg, tyre stiffness N/m."),
    ("[road]", "Road: psd = \"paper\" (Omega0 = 1/(2 pi), n1 = 2, n2 = 1.5) or \"iso8608\" (n0 = 0.1, w = 2); class A..H.\n# custom = { s0 = 16e-6, omega0 = 0.159, n1 = 2.0, n2 = 1.5 } replaces psd and class.\n# length and warmup in m; phases_file / profile_file import CSV roads."),
    ("[road.harmonics]", "Harmonics: d_omega in cycles/m, count N (257 covers 2.83 cycles/m)."),
    ("[integration]", "integrator = \"exact-w\" (default, dt 1e-3 s) or \"rk4\" (dt 2.5e-5 s); dt = ... sets the largest step in s; precision f32 or f64."),
    ("[weights]", "J = comfort * J1 + road_holding * J2 (eval, and the study's custom objective);\n# comfort_measure = \"raw\" (J1 = RMS m_s z''_s, the paper's) or \"wk\" (J1 = m_s a_w, ISO 2631-1)."),
    ("[search]", "Optimiser: \"ga\" or \"brent\"; genome \"stiffness\" or \"stiffness-damping\"; bounds N/m, N s/m, scale."),
    ("[search.ga]", "Genetic algorithm (the paper: population 50, 100 generations, crossover 0.8, migration 0.2)."),
    ("[search.brent]", "Bracketing search; xtol in N/m (default 1e-4 of the bounds' width)."),
    ("[study]", "models linear|mr|both; objective mixed|comfort|tyre|all|custom; linear_method freq|time; out = \"DIR\"."),
    ("[study.classic]", "Classic stiffness per objective, N/m (the paper's Table 1)."),
];

/// The configuration as TOML: the defaults with a comment above each table (`commented`), or
/// bare.
pub fn commented_default_config(commented: bool) -> String {
    let text = toml::to_string_pretty(&Config::default()).expect("config serialises");
    if !commented {
        return text;
    }
    let mut out = String::from("# suspgpu study configuration (`suspgpu run --config FILE`); flags override it.\n# Damper: add [damper] in SI units or [damper_paper] in the paper's per-cm units\n# (alpha, c0, k0, c1, k1, gamma, beta, a, n, x0); the default is the paper's damper.\n");
    for line in text.lines() {
        if let Some((_, note)) = SECTION_NOTES.iter().find(|(h, _)| *h == line.trim()) {
            out.push_str(&format!("\n# {note}\n"));
        }
        out.push_str(line);
        out.push('\n');
    }
    out.push_str("\n# The half car (or --vehicle half-car): vehicle_kind at the top of the file, and [half_car]\n# in SI units: masses kg, pitch inertia kg m^2 about the centre of mass G, a and b the\n# distances (> 0, m) from G forward to the front axle and back to the rear axle, seat_offset m\n# ahead of G; each axle's wheel (unsprung mass, tyre stiffness) in its own table. It reads\n# [vehicle] damping, not the quarter car's masses and tyre.\n");
    for line in crate::config::half_car_example().lines() {
        out.push_str(format!("# {line}").trim_end());
        out.push('\n');
    }
    out
}
