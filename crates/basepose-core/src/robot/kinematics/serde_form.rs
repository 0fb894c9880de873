//! The serde form of a [`SerialChain`] (feature `serde`): its description only (joints,
//! limits, links and the steps between them), not the hot-path caches, which
//! deserialization rebuilds after checking the description. A corrupted or hand-made
//! state is then an [`Error`], never an out-of-range index in the forward kinematics.

use serde::{Deserialize, Serialize};

use super::frames::{Fixed, HotJoint, Motion, Step};
use super::{JointKind, SerialChain};
use crate::error::Error;
use crate::geometry::pose::check_pose;

/// What a serialized chain holds.
#[derive(Serialize, Deserialize)]
pub(super) struct ChainForm {
    names: Vec<String>,
    kinds: Vec<JointKind>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    link_names: Vec<String>,
    steps: Vec<Step>,
    motions: Vec<Motion>,
}

impl From<SerialChain> for ChainForm {
    fn from(c: SerialChain) -> Self {
        Self {
            motions: c.hot.iter().map(|h| h.motion).collect(),
            names: c.names,
            kinds: c.kinds,
            lower: c.lower,
            upper: c.upper,
            link_names: c.link_names,
            steps: c.steps,
        }
    }
}

fn invalid(reason: String) -> Error {
    Error::Degenerate {
        what: "serialized SerialChain",
        reason,
    }
}

impl TryFrom<ChainForm> for SerialChain {
    type Error = Error;

    fn try_from(f: ChainForm) -> Result<Self, Error> {
        let n = f.names.len();
        if [f.kinds.len(), f.lower.len(), f.upper.len(), f.motions.len()] != [n; 4] {
            return Err(invalid(format!(
                "{n} joint names but {} kinds, {} lower and {} upper limits, {} motions",
                f.kinds.len(),
                f.lower.len(),
                f.upper.len(),
                f.motions.len()
            )));
        }
        for (i, (lo, hi)) in f.lower.iter().zip(&f.upper).enumerate() {
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(invalid(format!("joint {i}: limits [{lo}, {hi}]")));
            }
        }
        for (i, m) in f.motions.iter().enumerate() {
            let a = m.axis();
            let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
            if !((norm - 1.0).abs() <= 1e-9) {
                return Err(invalid(format!("joint {i}: axis of length {norm}, not a unit vector")));
            }
        }
        // The steps in the order the builders write them: links 0, 1, … and joints 0, 1, …
        let (mut joints, mut links) = (0usize, 0usize);
        for step in &f.steps {
            match step {
                Step::Joint(i) if *i == joints => joints += 1,
                Step::Link(k) if *k == links => links += 1,
                Step::Fixed(p) => check_pose("SerialChain step", p)?,
                other => return Err(invalid(format!("step {other:?} out of order"))),
            }
        }
        if joints != n || links != f.link_names.len() || links == 0 {
            return Err(invalid(format!(
                "steps with {joints} joints and {links} links for {n} joints and {} links",
                f.link_names.len()
            )));
        }
        let mut chain = SerialChain {
            hot: f
                .motions
                .iter()
                .map(|&motion| HotJoint {
                    before: Fixed::IDENTITY,
                    motion,
                    offset: 0.0,
                })
                .collect(),
            names: f.names,
            kinds: f.kinds,
            lower: f.lower,
            upper: f.upper,
            link_names: f.link_names,
            steps: f.steps,
            tip: Fixed::IDENTITY,
        };
        chain.finish();
        Ok(chain)
    }
}
