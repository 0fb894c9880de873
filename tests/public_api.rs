//! The Rust names and signatures a first program uses (the public contract): renaming or
//! changing one fails this build, so a breaking change is seen before it lands. The old
//! module paths are checked too: they keep working.

// The fn-pointer types spell out the signatures on purpose.
#![allow(clippy::type_complexity)]

use basepose_core::nalgebra::{Vector2, Vector3};
use basepose_core::{
    estimate_camera, examples, locate_base, planar_correction, planar_pose, project_points, solve_lines,
    CameraEstimate, Error, ErrorKind, EstimateOptions, HexagonTarget, Intrinsics, LineOptions, Location, Locator, Pose,
    Result, Sensor, SerialChain, Target,
};

#[test]
fn first_program_signatures() {
    let _: fn(&[Vector3<f64>], &Sensor, &Intrinsics, &Pose) -> Result<Vec<Vector2<f64>>> = project_points;
    let _: fn(&[Vector3<f64>], &[Vector2<f64>], &Sensor, &EstimateOptions) -> Result<CameraEstimate> = estimate_camera;
    let _: fn(&[Vector3<f64>], &[Vector2<f64>], &Sensor, &LineOptions) -> Result<CameraEstimate> = solve_lines;
    let _: fn(&Pose, &Pose, &Pose) -> Pose = locate_base;
    let _: fn(&Pose) -> (f64, f64, f64) = planar_pose;
    let _: fn(&Pose, &Pose) -> (f64, f64, f64) = planar_correction;
    let _: fn(Sensor, Vec<Vector3<f64>>, SerialChain, Pose) -> Result<Locator> = Locator::new;
    let _: fn(&Locator, &[Vector2<f64>], &[f64]) -> Result<Location> = Locator::locate_pixels;
    let _: fn() -> Result<SerialChain> = examples::youbot;
    let _: fn() -> Result<Pose> = examples::youbot_hand_from_camera;
    let _: fn() -> Result<SerialChain> = examples::ur5;
    let _: fn() -> Result<Pose> = examples::ur5_hand_from_camera;
    let _: fn(f64, f64) -> Result<Intrinsics> = Intrinsics::new;
    let _: fn() -> Sensor = Sensor::paper;
}

#[test]
fn target_signatures() {
    use basepose_core::{
        detect_apriltags, detect_chessboard, AprilTagOptions, AprilTagTarget, ChessboardOptions, ChessboardTarget,
        GrayImage, RivalMinimum, TagDetection, TagFamily, TagSpec,
    };
    let _: fn(&GrayImage, usize, usize, &ChessboardOptions) -> Result<Vec<Vector2<f64>>> = detect_chessboard;
    let _: fn(&GrayImage, &AprilTagOptions) -> Result<Vec<TagDetection>> = detect_apriltags;
    let _: fn(usize, usize, f64) -> Result<ChessboardTarget> = ChessboardTarget::new;
    let _: fn(Vec<TagSpec>, TagFamily) -> Result<AprilTagTarget> = AprilTagTarget::new;
    let _: fn(u32, f64, TagFamily) -> Result<AprilTagTarget> = AprilTagTarget::single;
    let _: fn(u32, f64, Pose) -> TagSpec = TagSpec::new;
    let _: fn(&str) -> Result<TagFamily> = TagFamily::parse;
    let _: fn(&CameraEstimate) -> &Option<RivalMinimum> = |e| &e.rival;
}

#[test]
fn old_module_paths_keep_working() {
    let _: fn(&[Vector3<f64>], &[Vector2<f64>], &Sensor, &EstimateOptions) -> Result<CameraEstimate> =
        basepose_core::refine::estimate_camera;
    let _: fn(&[Vector3<f64>], &[Vector2<f64>], &Sensor, &LineOptions) -> Result<CameraEstimate> =
        basepose_core::lines::solve_lines;
    let _ = basepose_core::kinematics::examples::YOUBOT_URDF;
    let _: fn(&Pose, &Pose, &Pose) -> Pose = basepose_core::base::locate_base;
}

#[test]
fn errors_are_send_sync_clone_and_keep_their_source() {
    fn assert_traits<T: std::error::Error + Send + Sync + Clone + 'static>() {}
    assert_traits::<Error>();
    let err = SerialChain::from_urdf_file("/nonexistent/arm.urdf", "a", "b").unwrap_err();
    assert_eq!(err.kind(), ErrorKind::Io);
    assert!(std::error::Error::source(&err).is_some());
}

/// A glob import does not shadow std's two-parameter `Result`.
mod glob_import {
    #[allow(unused_imports)]
    use basepose_core::*;

    fn std_result() -> Result<(), Box<dyn std::error::Error>> {
        Ok(())
    }

    #[test]
    fn two_parameter_result_still_works() {
        assert!(std_result().is_ok());
    }
}

#[test]
fn targets_are_trait_objects() {
    let t: Box<dyn Target> = Box::new(HexagonTarget::new(examples::paper_bolt()).unwrap());
    assert_eq!(t.object_points().len(), 6);
    assert_eq!(t.min_points(), 6);
    assert!(!t.is_planar());
}
