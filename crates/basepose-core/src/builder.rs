//! Builder methods for the options structs.
//!
//! The options structs are `#[non_exhaustive]` so that a new field is not a breaking change;
//! outside the crate they are built from `Default` and these `with_*` methods instead of a
//! struct literal. Uses nothing of the crate.

/// Generates `pub fn with_<field>(self, value) -> Self` for the listed fields of an options
/// struct. Fields in the `optional { .. }` group are `Option<T>` and their methods take
/// `impl Into<Option<T>>`, so both `with_x(1.0)` and `with_x(None)` read naturally.
macro_rules! with_methods {
    ($ty:ident { $($method:ident => $field:ident : $t:ty),* $(,)? }
     $(optional { $($omethod:ident => $ofield:ident : $ot:ty),* $(,)? })?) => {
        impl $ty {
            $(
                #[doc = concat!("These options with [`", stringify!($field), "`](Self::", stringify!($field), ") set to `value`.")]
                #[must_use]
                pub fn $method(mut self, value: $t) -> Self {
                    self.$field = value;
                    self
                }
            )*
            $($(
                #[doc = concat!("These options with [`", stringify!($ofield), "`](Self::", stringify!($ofield), ") set to `value` (`None` clears it).")]
                #[must_use]
                pub fn $omethod(mut self, value: impl Into<Option<$ot>>) -> Self {
                    self.$ofield = value.into();
                    self
                }
            )*)?
        }
    };
}

pub(crate) use with_methods;
