//! Which way round a target's contrast is, for detection and rendering.

use crate::error::{Error, Result};

/// Which way round the target's contrast is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Polarity {
    /// Detection: try both. Rendering: the target at `foreground`, as given.
    Auto,
    /// A bright target on a darker background (rendering: the target at the brighter of
    /// the two levels).
    #[default]
    Bright,
    /// A dark target on a brighter background (rendering: the target at the darker level).
    Dark,
}

impl Polarity {
    /// The name used in configs and bindings.
    pub fn name(&self) -> &'static str {
        match self {
            Polarity::Auto => "auto",
            Polarity::Bright => "bright",
            Polarity::Dark => "dark",
        }
    }
}

impl std::str::FromStr for Polarity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Polarity::Auto),
            "bright" => Ok(Polarity::Bright),
            "dark" => Ok(Polarity::Dark),
            other => Err(Error::UnknownChoice {
                argument: "polarity",
                value: other.to_string(),
                allowed: "\"auto\", \"bright\", \"dark\"",
            }),
        }
    }
}
