//! The help shows the configuration's own defaults, grouped by topic; completions are generated.

use std::process::Command;
use suspgpu::config::Config;

fn suspgpu(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn run_help_groups_flags_and_shows_the_config_defaults() {
    let help = suspgpu(&["run", "--help"]);
    let d = Config::default();
    for heading in ["Study:", "Genetic algorithm:", "Output:"] {
        assert!(help.contains(heading), "no {heading} in\n{help}");
    }
    for shown in [
        format!("[default: {}]", d.search.ga.population),
        format!("[default: {}]", d.search.ga.stall_generations),
        format!(
            "[default: {}:{}]",
            d.search.ks_bounds[0], d.search.ks_bounds[1]
        ),
    ] {
        assert!(help.contains(&shown), "no {shown} in\n{help}");
    }
    assert!(help.contains("-o, --out <DIR>") && help.contains("-q, --quiet"));
}

#[test]
fn completions_name_the_subcommands() {
    let bash = suspgpu(&["completions", "bash"]);
    assert!(bash.contains("complete") && bash.contains("suspgpu") && bash.contains("run"));
}
