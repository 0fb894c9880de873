//! The `basepose` binary run as a subprocess on the shipped examples: exit codes, JSON
//! fields and numbers against the library.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn basepose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_basepose"))
        .args(args)
        .current_dir(root())
        .output()
        .expect("run basepose")
}

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("basepose-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write tmp");
    p
}

#[test]
fn solve_example_json_matches_truth() {
    let out = basepose(&[
        "solve",
        "--config",
        "examples/paper.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
        "--format",
        "json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON document");
    // Pixels rounded to 1/1000 px: f within 0.1 %, the centre within 0.01 cm of (0, -18, 33.6).
    let f = v["focal_mm"].as_f64().expect("focal_mm");
    assert!((f - 17.5).abs() < 0.0175, "f = {f}");
    let c: Vec<f64> = v["camera_centre"]
        .as_array()
        .expect("centre")
        .iter()
        .filter_map(|x| x.as_f64())
        .collect();
    for (got, want) in c.iter().zip([0.0, -18.0, 33.6]) {
        assert!((got - want).abs() < 0.01, "{c:?}");
    }
    assert_eq!(v["units"], "cm");
    assert_eq!(v["observability"]["poorly_determined"], true);
}

#[test]
fn solve_human_table() {
    let out = basepose(&[
        "solve",
        "--config",
        "examples/paper.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("focal length") && text.contains("camera centre"),
        "{text}"
    );
}

#[test]
fn config_errors_exit_2_and_name_the_field() {
    let cfg = std::fs::read_to_string(root().join("examples/paper.toml")).expect("example");
    let unknown = tmp("unknown.toml", &cfg.replace("[solver]", "[solver]\nbogus = 1"));
    let out = basepose(&[
        "solve",
        "--config",
        unknown.to_str().unwrap(),
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bogus") && err.contains("unknown.toml"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");

    let bad_pitch = tmp("pitch.toml", &cfg.replace("dx = 0.0085", "dx = -1.0"));
    let out = basepose(&[
        "solve",
        "--config",
        bad_pitch.to_str().unwrap(),
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("dx"));

    let wrong_type = tmp("type.toml", &cfg.replace("width = 768", "width = \"wide\""));
    let out = basepose(&[
        "solve",
        "--config",
        wrong_type.to_str().unwrap(),
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("width"));

    let out = basepose(&[
        "solve",
        "--config",
        "missing.toml",
        "--pixels",
        "examples/paper_150_pixels.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.toml"));
}

#[test]
fn processing_errors_exit_1() {
    let five = tmp("five.csv", "x,y\n1,2\n3,4\n5,7\n8,1\n9,9\n");
    let out = basepose(&[
        "solve",
        "--config",
        "examples/paper.toml",
        "--pixels",
        five.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2), "count mismatch is a usage error");
    let mut cfg = std::fs::read_to_string(root().join("examples/paper.toml")).expect("example");
    cfg = cfg.replace("  [4.0, 2.0, 0.25],\n", "");
    let five_cfg = tmp("five.toml", &cfg);
    let out = basepose(&[
        "solve",
        "--config",
        five_cfg.to_str().unwrap(),
        "--pixels",
        five.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("need at least 6, got 5"), "{err}");
}
