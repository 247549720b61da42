//! Parameter checks shared by the controller and the plant: one error type that names the
//! variable (as the FMU exposes it), its value and the limit, and the checks that produce it.

use core::fmt;

/// A parameter that failed validation: names the variable (as in the FMU), the value and the limit.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    /// Variable name as the FMU exposes it, e.g. `motor.L_s`.
    pub name: &'static str,
    pub value: f64,
    /// The violated requirement in words, e.g. `"> 0"` or `"in [0, 1]"`.
    pub requirement: String,
}

impl ParamError {
    pub fn new(name: &'static str, value: f64, requirement: impl Into<String>) -> Self {
        ParamError {
            name,
            value,
            requirement: requirement.into(),
        }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "parameter {} = {} is invalid: it must be {}",
            self.name, self.value, self.requirement
        )
    }
}

impl std::error::Error for ParamError {}

/// `value` must be finite and satisfy `ok`; otherwise the error names `requirement`.
pub fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: impl Into<String>,
) -> Result<(), ParamError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(ParamError::new(name, value, requirement))
    }
}

/// `value` must be finite and strictly positive.
pub fn positive(name: &'static str, value: f64) -> Result<(), ParamError> {
    check(name, value, value > 0.0, "finite and > 0")
}

/// `value` must be finite and ≥ 0.
pub fn non_negative(name: &'static str, value: f64) -> Result<(), ParamError> {
    check(name, value, value >= 0.0, "finite and >= 0")
}

/// `value` must be finite and in [lo, hi] (the requirement is written only on failure).
pub fn in_range(name: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ParamError::new(
            name,
            value,
            format!("finite and in [{lo}, {hi}]"),
        ))
    }
}
