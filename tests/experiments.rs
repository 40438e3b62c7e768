//! The upper-body experiments end to end (reduced where they are long).
mod common;
use wbhold::experiments::arm::{ArmExperiment, circle, reach};
use wbhold_control::Variant;

#[test]
fn feedforward_lowers_circle_error_against_pd() {
    let task = common::load_task("stand.toml");
    let out = common::scratch("exp_circle");
    let opts = ArmExperiment {
        variants: vec![Variant::Full, Variant::Pd],
        ..ArmExperiment::default()
    };
    let rows = circle(&task, &opts, &out).expect("circle experiment");
    let (full, pd) = (&rows["full"], &rows["pd"]);
    eprintln!(
        "circle: full {:.2} %, pd {:.2} %",
        full.mean_error_pct, pd.mean_error_pct
    );
    assert!(!full.fell && !pd.fell);
    assert!(
        full.mean_error_pct < 2.0,
        "full controller: {:.2} % of the radius",
        full.mean_error_pct
    );
    assert!(
        pd.mean_error_pct > 3.0 * full.mean_error_pct,
        "feedforward + velocity loop should beat PD by far: {:.2} vs {:.2} %",
        full.mean_error_pct,
        pd.mean_error_pct
    );
    for f in ["results.json", "results.md", "results.csv", "circle.png"] {
        assert!(out.join(f).exists(), "{f} written");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(json["circle"]["variants"]["full"]["mean_error_pct"].is_number());
}

#[test]
fn reach_full_controller_meets_its_targets() {
    let task = common::load_task("stand.toml");
    let out = common::scratch("exp_reach");
    let opts = ArmExperiment {
        variants: vec![Variant::Full],
        ..ArmExperiment::default()
    };
    let rows = reach(&task, &opts, &out).expect("reach experiment");
    let r = &rows["full"];
    eprintln!(
        "reach full: E_x {:.3} mm, T_min {:?}",
        r.e_x_mm, r.t_min_steps
    );
    assert_eq!(r.reached, 10, "every target reached within 10 mm");
    assert!(r.e_x_mm < 1.0, "E_x {:.3} mm", r.e_x_mm);
    assert!(
        r.t_min_steps.is_some_and(|t| t < 1000.0),
        "T_min {:?}",
        r.t_min_steps
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(json["reach"]["variants"]["full"]["E_x_mm"].is_number());
    assert!(json["reach"]["variants"]["full"]["T_min_steps"].is_number());
}
