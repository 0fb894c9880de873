//! A new user's first hour, as subprocess tests: known intrinsics respected by `solve` and
//! `locate`, `sweep` on built-in defaults into a folder that does not exist yet, readable
//! CSV numbers, NEES median and coverage, uncertainties that show their digits.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::path::PathBuf;

mod common;
use common::{basepose, basepose_in, scratch_dir, text};

fn fresh_dir(name: &str) -> PathBuf {
    scratch_dir("frictions", name)
}

#[test]
fn solve_uses_the_configs_focal_length() {
    let out = basepose(&[
        "solve",
        "--config",
        "examples/youbot_paper.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
        "--format",
        "json",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["focal_mm"], 17.5);
    assert_eq!(v["scale"], 1.0);
    assert_eq!(v["observability"]["poorly_determined"], false);
    let c: Vec<f64> = v["camera_centre"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for (got, want) in c.iter().zip([0.0, -18.0, 33.6]) {
        assert!((got - want).abs() < 0.01, "{c:?}");
    }
    let out = basepose(&[
        "solve",
        "--config",
        "examples/youbot_paper.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    let s = text(&out.stdout);
    assert!(s.contains("17.5000 mm (fixed)") && !s.contains("fix f and S"), "{s}");
    // Without a focal length, the linear solver and its advice, as before.
    let out = basepose(&[
        "solve",
        "--config",
        "examples/paper.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert!(text(&out.stdout).contains("fix f and S"));
}

#[test]
fn locate_with_known_intrinsics_is_not_poorly_determined_and_shows_its_digits() {
    let d = fresh_dir("locate");
    let img = d.join("frame.png");
    let o = basepose(&[
        "render",
        "--config",
        "examples/youbot_paper.toml",
        "-o",
        img.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = basepose(&[
        "locate",
        "--config",
        "examples/youbot_paper.toml",
        "--image",
        img.to_str().unwrap(),
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["camera"]["observability"]["poorly_determined"], false);
    let out = basepose(&[
        "locate",
        "--config",
        "examples/youbot_paper.toml",
        "--image",
        img.to_str().unwrap(),
    ]);
    let s = text(&out.stdout);
    // σ = 0.01 px gives a std of some µm: never "± 0.00000".
    assert!(!s.contains("± 0.00000 ") && !s.contains("± 0.0000 "), "{s}");
    let x_line = s.lines().find(|l| l.starts_with("base x ")).expect("base x line");
    let sd: &str = x_line.split('±').nth(1).unwrap().split_whitespace().next().unwrap();
    let digits = sd.trim_start_matches(['0', '.']);
    assert_eq!(digits.len(), 2, "two significant digits of the std: {x_line}");
    assert!(s.contains("focal length      17.5000 mm (fixed)"), "{s}");
}

#[test]
fn sweep_runs_on_defaults_into_a_new_folder_with_readable_numbers() {
    let d = fresh_dir("sweep");
    let out = basepose_in(
        &d,
        &[
            "sweep",
            "--trials",
            "40",
            "--noise",
            "1:2:1",
            "-o",
            "new/dir/fig5.csv",
            "--plot",
            "plots/fig5.png",
        ],
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(d.join("plots/fig5.png").exists());
    let csv = std::fs::read_to_string(d.join("new/dir/fig5.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for c in ["refined_nees_mean", "refined_nees_median", "refined_nees_coverage_95"] {
        assert!(header.contains(&c), "{header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let at = |r: &[&str], name: &str| r[header.iter().position(|h| *h == name).unwrap()].to_string();
    assert_eq!(at(&rows[0], "sigma_px"), "0.25");
    assert_eq!(at(&rows[1], "sigma_px"), "0.5");
    assert!(!csv.contains("e-") && !csv.contains("e+"), "plain decimals: {csv}");
    for r in &rows {
        let median: f64 = at(r, "refined_nees_median").parse().unwrap();
        let mean: f64 = at(r, "refined_nees_mean").parse().unwrap();
        let coverage: f64 = at(r, "refined_nees_coverage_95").parse().unwrap();
        assert!(median > 0.0 && median <= mean.max(median), "{median} {mean}");
        assert!((0.0..=1.0).contains(&coverage), "{coverage}");
    }
    // The default -o is out/sweep.csv, created too.
    let out = basepose_in(&d, &["sweep", "--trials", "5", "--noise", "1", "--format", "json"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(d.join("out/sweep.csv").exists());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["camera_pose"], "the paper's 150° view (no [arm] in the config)");
    assert!(v["rows"][0]["refined_nees_median"].is_number());
}
