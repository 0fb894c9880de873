//! Closed choices (solver method, loss, polarity, ...) as Python enum classes.
//!
//! Each choice is a pyclass enum (`bp.LineMethod.PAPER`) whose members also equal, hash
//! and print as their string names, so `method="paper"` (API.md spells the defaults as
//! strings) and `method=bp.LineMethod.PAPER` are the same argument, a typo in either form
//! raises `InvalidInputError` listing the choices, and results that report a choice
//! (`CameraEstimate.method`) compare equal to both.

/// Defines a pyclass enum `$py` (Python name `$pyname`) whose members are `$member`
/// with string names `$text`, and its `from_arg`/`name` helpers.
macro_rules! py_choice {
    (
        $(#[doc = $doc:literal])*
        $py:ident, $pyname:literal {
            $( $(#[doc = $vdoc:literal])* $variant:ident = $member:literal / $text:literal ),+ $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[pyo3::pyclass(frozen, name = $pyname, module = "basepose")]
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        pub enum $py {
            $( $(#[doc = $vdoc])* #[pyo3(name = $member)] $variant ),+
        }

        impl $py {
            /// Every member with its string name.
            const ALL: &'static [($py, &'static str)] = &[$( ($py::$variant, $text) ),+];

            /// The member's string name (`"paper"`).
            pub fn name(self) -> &'static str {
                match self { $( $py::$variant => $text ),+ }
            }

            /// The optional argument `arg` (`None` means `default`).
            pub fn from_opt(
                obj: Option<&pyo3::Bound<'_, pyo3::PyAny>>,
                arg: &str,
                default: Self,
            ) -> pyo3::PyResult<Self> {
                use pyo3::types::PyAnyMethods;
                match obj {
                    Some(o) if !o.is_none() => Self::from_arg(o, arg),
                    _ => Ok(default),
                }
            }

            /// The argument `arg` given as a member of this enum or as its string name.
            pub fn from_arg(obj: &pyo3::Bound<'_, pyo3::PyAny>, arg: &str) -> pyo3::PyResult<Self> {
                use pyo3::types::PyAnyMethods;
                if let Ok(member) = obj.cast::<$py>() {
                    return Ok(*member.get());
                }
                let Ok(text) = obj.extract::<String>() else {
                    return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                        "{arg}: expected {} or str, got {}",
                        $pyname,
                        obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
                    )));
                };
                Self::ALL
                    .iter()
                    .find(|(_, t)| t.eq_ignore_ascii_case(&text))
                    .map(|(m, _)| *m)
                    .ok_or_else(|| {
                        let names: Vec<String> = Self::ALL.iter().map(|(_, t)| format!("{t:?}")).collect();
                        crate::errors::invalid(arg, format!("{text:?} is not one of {}", names.join(", ")))
                    })
            }
        }

        #[pyo3::pymethods]
        impl $py {
            /// The member's string name.
            fn __str__(&self) -> &'static str {
                self.name()
            }

            fn __repr__(&self) -> String {
                let member = match self { $( $py::$variant => $member ),+ };
                format!("{}.{}", $pyname, member)
            }

            /// Pickles as `getattr(Class, "MEMBER")`: the very member on unpickling.
            fn __reduce__<'py>(
                slf: &pyo3::Bound<'py, Self>,
            ) -> pyo3::PyResult<(pyo3::Bound<'py, pyo3::PyAny>, (pyo3::Bound<'py, pyo3::types::PyType>, &'static str))> {
                use pyo3::types::PyAnyMethods;
                let member = match *slf.get() { $( $py::$variant => $member ),+ };
                let getattr = slf.py().import("builtins")?.getattr("getattr")?;
                Ok((getattr, (slf.as_any().get_type(), member)))
            }

            fn __hash__(&self, py: pyo3::Python<'_>) -> pyo3::PyResult<isize> {
                use pyo3::types::PyAnyMethods;
                // Equal to its string name, so it must hash like it (Python's str hash).
                pyo3::types::PyString::new(py, self.name()).hash()
            }

            fn __richcmp__(
                &self,
                other: &pyo3::Bound<'_, pyo3::PyAny>,
                op: pyo3::basic::CompareOp,
            ) -> pyo3::PyResult<pyo3::Py<pyo3::PyAny>> {
                use pyo3::types::PyAnyMethods;
                use pyo3::IntoPyObjectExt;
                let py = other.py();
                let equal = if let Ok(member) = other.cast::<$py>() {
                    *member.get() == *self
                } else if let Ok(text) = other.extract::<String>() {
                    text.eq_ignore_ascii_case(self.name())
                } else {
                    return Ok(py.NotImplemented());
                };
                match op {
                    pyo3::basic::CompareOp::Eq => equal.into_py_any(py),
                    pyo3::basic::CompareOp::Ne => (!equal).into_py_any(py),
                    _ => Ok(py.NotImplemented()),
                }
            }

            /// The member named `name` (its string form).
            #[staticmethod]
            fn from_name(name: &pyo3::Bound<'_, pyo3::PyAny>) -> pyo3::PyResult<Self> {
                Self::from_arg(name, "name")
            }

            /// All members, in declaration order.
            #[staticmethod]
            fn members() -> Vec<$py> {
                Self::ALL.iter().map(|(m, _)| *m).collect()
            }

            /// The member's string name.
            #[getter]
            fn value(&self) -> &'static str {
                self.name()
            }
        }
    };
}

pub(crate) use py_choice;
