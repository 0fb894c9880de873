//! The health checks of `basepose locate` run as a subprocess: an image of another size
//! than the config's camera is an error naming both sizes (exit 2); a target in the wrong
//! unit gives a pose that is printed but suspect (exit 3, or 0 with `--allow-suspect`);
//! `[checks]` thresholds are read and checked; output folders are created.
#![allow(clippy::expect_used, clippy::unwrap_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{basepose, root, scratch_dir, text};

fn dir(name: &str) -> PathBuf {
    scratch_dir("checks", name)
}

fn example() -> String {
    std::fs::read_to_string(root().join("examples/youbot_paper.toml")).expect("example config")
}

/// A config beside the test's files, with `edit` applied to the example's text.
fn config(d: &Path, name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let p = d.join(name);
    std::fs::write(&p, edit(example())).expect("write config");
    p
}

/// The example's frame rendered by `basepose render` with the config `cfg`.
fn render(cfg: &Path, out: &Path) {
    let o = basepose(&["render", "--config", cfg.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn locate(cfg: &Path, img: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "locate",
        "--config",
        cfg.to_str().unwrap(),
        "--image",
        img.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    basepose(&args)
}

#[test]
fn good_frame_is_ok_and_exits_0() {
    let d = dir("good");
    let cfg = root().join("examples/youbot_paper.toml");
    let img = d.join("frame.png");
    render(&cfg, &img);
    let out = locate(&cfg, &img, &["--format", "json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "ok", "{v}");
    assert_eq!(v["warnings"].as_array().unwrap().len(), 0);
    let out = locate(&cfg, &img, &[]);
    assert_eq!(out.status.code(), Some(0));
    assert!(
        text(&out.stdout).starts_with("status          ok\n"),
        "{}",
        text(&out.stdout)
    );
}

#[test]
fn image_twice_the_configured_size_is_an_error_naming_both_sizes() {
    let d = dir("twice");
    // The same view on a sensor of twice the resolution (half the pixel pitch).
    let big_cfg = config(&d, "big.toml", |s| {
        s.replace("width = 768", "width = 1536")
            .replace("height = 494", "height = 988")
            .replace("dx = 0.0085", "dx = 0.00425")
            .replace("dy = 0.0098", "dy = 0.0049")
            .replace("cx = 384.0", "cx = 768.0")
            .replace("cy = 247.0", "cy = 494.0")
    });
    let img = d.join("big.png");
    render(&big_cfg, &img);
    let out = locate(&root().join("examples/youbot_paper.toml"), &img, &[]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stdout));
    let err = text(&out.stderr);
    assert!(err.contains("1536×988") && err.contains("768×494"), "{err}");
    assert!(err.contains("big.png") && err.contains("youbot_paper.toml"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(out.stdout.is_empty(), "no pose for the wrong image");
}

#[test]
fn target_in_the_wrong_unit_is_printed_suspect_and_exits_3() {
    let d = dir("units");
    let img = d.join("frame.png");
    render(&root().join("examples/youbot_paper.toml"), &img);
    let mm = config(&d, "mm.toml", |s| s.replace("units = \"cm\"", "units = \"mm\""));
    let out = locate(&mm, &img, &["--format", "json"]);
    assert_eq!(out.status.code(), Some(3), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the pose is still printed");
    assert_eq!(v["status"], "suspect");
    let checks: Vec<&str> = v["failed_checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert!(checks.contains(&"offset"), "{checks:?}");
    let dz = v["out_of_plane"]["dz"].as_f64().unwrap();
    assert!(dz.abs() > 0.02, "dz {dz}");
    assert_eq!(v["warnings"].as_array().unwrap().len(), checks.len());
    let err = text(&out.stderr);
    assert!(
        err.starts_with("basepose: suspect: ") && err.contains("--allow-suspect"),
        "{err}"
    );

    // Human output: status and the reasons on stdout, before the numbers.
    let out = locate(&mm, &img, &[]);
    assert_eq!(out.status.code(), Some(3));
    let s = text(&out.stdout);
    assert!(s.starts_with("status          suspect\nwarning         "), "{s}");
    assert!(s.contains("base height") && s.contains("base x  "), "{s}");

    // --allow-suspect: the same output, exit 0.
    let out = locate(&mm, &img, &["--allow-suspect", "--format", "json"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["status"], "suspect");

    // A check turned off in [checks] no longer fires.
    let off = config(&d, "off.toml", |s| {
        s.replace("units = \"cm\"", "units = \"mm\"") + "\n[checks]\nmax_offset_m = inf\nmax_tilt_deg = inf\n"
    });
    let v: serde_json::Value =
        serde_json::from_slice(&locate(&off, &img, &["--allow-suspect", "--format", "json"]).stdout).expect("json");
    let checks = v["failed_checks"].as_array().unwrap();
    assert!(!checks.iter().any(|c| c == "offset" || c == "tilt"), "{checks:?}");
}

#[test]
fn checks_section_is_validated() {
    let d = dir("bad");
    let img = d.join("frame.png");
    render(&root().join("examples/youbot_paper.toml"), &img);
    let bad = config(&d, "neg.toml", |s| s + "\n[checks]\nmax_tilt_deg = -1.0\n");
    let out = locate(&bad, &img, &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("checks.max_tilt_deg"),
        "{}",
        text(&out.stderr)
    );
    let unknown = config(&d, "unknown.toml", |s| s + "\n[checks]\nmax_bogus = 1.0\n");
    let out = locate(&unknown, &img, &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(text(&out.stderr).contains("max_bogus"), "{}", text(&out.stderr));
    // A strict threshold makes the good frame suspect.
    let strict = config(&d, "strict.toml", |s| s + "\n[checks]\nmax_position_std_m = 1e-9\n");
    let out = locate(&strict, &img, &["--format", "json"]);
    assert_eq!(out.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["failed_checks"], serde_json::json!(["position_std"]));
}

#[test]
fn annotate_creates_its_folder_and_keeps_the_pose() {
    let d = dir("annotate");
    let cfg = root().join("examples/youbot_paper.toml");
    let img = d.join("frame.png");
    render(&cfg, &img);
    let ann = d.join("new").join("deeper").join("a.png");
    let out = locate(&cfg, &img, &["--annotate", ann.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(ann.exists());
    assert!(text(&out.stdout).contains("base x  "));
}

#[test]
fn help_documents_the_exit_codes() {
    let out = basepose(&["--help"]);
    let s = text(&out.stdout);
    assert!(
        s.contains("Exit status") && s.contains("3 a result printed but suspect"),
        "{s}"
    );
    let out = basepose(&["locate", "--help"]);
    assert!(text(&out.stdout).contains("--allow-suspect"));
}

#[test]
fn batch_writes_suspect_frames_with_their_reasons() {
    let d = dir("batch");
    let images = d.join("images");
    std::fs::create_dir_all(&images).unwrap();
    render(&root().join("examples/youbot_paper.toml"), &images.join("f1.png"));
    let q = "1.9072086848903205,0.9930129324664889,-3.3183892711532783,0.11618513816548845,3.254840359012415";
    let joints = d.join("joints.csv");
    std::fs::write(&joints, format!("image,q1,q2,q3,q4,q5\nf1.png,{q}\n")).unwrap();
    let mm = config(&d, "mm.toml", |s| s.replace("units = \"cm\"", "units = \"mm\""));
    let csv = d.join("out").join("b.csv");
    let out = basepose(&[
        "batch",
        "--config",
        mm.to_str().unwrap(),
        "--images",
        images.to_str().unwrap(),
        "--joints",
        joints.to_str().unwrap(),
        "-o",
        csv.to_str().unwrap(),
        "--format",
        "json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!((v["ok"].as_u64(), v["suspect"].as_u64()), (Some(1), Some(1)), "{v}");
    assert_eq!(v["frames"][0]["status"], "suspect");
    let rows = std::fs::read_to_string(&csv).unwrap();
    let row = rows.lines().nth(1).unwrap();
    assert!(
        row.starts_with("f1.png,\"suspect: base height") || row.starts_with("f1.png,suspect: base height"),
        "{row}"
    );
}
