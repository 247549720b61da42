//! The models behind the FMUs, described by one table of variables each, and the generic
//! pieces that come from a table: start values, range checks, modelDescription.xml and the GUID.
//!
//! Plain safe Rust: the C boundary lives in `fmi2` (in the FMU crates).

pub mod controller;
pub mod doc;
pub mod plant;
pub mod profiles;
pub mod ssp;
pub mod state_io;
pub mod table3;
pub mod var;
pub mod xml;

pub use var::{AccessType, Causality, Var, VarType, Variability};

/// The LogCategories every model declares, followed by its own ones:
/// `log_categories![("logController", "…")]`.
#[macro_export]
macro_rules! log_categories {
    ($(($name:expr, $desc:expr)),* $(,)?) => {
        &[
            ("logEvents", "FMI calls and events"),
            ("logStatusWarning", "warnings"),
            ("logStatusError", "errors"),
            ("logStatusFatal", "fatal errors"),
            ("logAll", "everything"),
            $(($name, $desc),)*
        ]
    };
}

/// Static facts about a model.
pub struct ModelInfo {
    pub model_identifier: &'static str,
    pub model_name: &'static str,
    pub description: &'static str,
    /// DefaultExperiment stepSize and stopTime (s).
    pub default_step: f64,
    pub default_stop: f64,
    /// LogCategories (name, description).
    pub log_categories: &'static [(&'static str, &'static str)],
}

/// How a step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The step was refused; the state is as before the call (fmi2Error).
    Error(String),
    /// The simulation cannot go on (fmi2Discard with Terminated = true).
    Terminate(String),
}

/// A message a model raises during a step, for the importer's log (e.g. loss of lock).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelEvent {
    /// Logged with fmi2Warning (true) or fmi2OK (false).
    pub warning: bool,
    /// One of the model's log categories.
    pub category: &'static str,
    pub text: String,
}

/// A model the generic FMI glue can serve.
pub trait Model: Clone + Default + Send + 'static {
    fn info() -> &'static ModelInfo;
    /// The one table of variables.
    fn vars() -> &'static [Var<Self>];
    /// Check the parameters as a whole (coherence, beyond per-variable ranges).
    fn validate(&self) -> Result<(), String>;
    /// Build the numeric core from the parameters (at the end of initialization).
    fn start(&mut self, t_start: f64) -> Result<(), String>;
    /// Pass changed tunable parameters to the running core (state kept).
    fn apply_params(&mut self) -> Result<(), String>;
    /// Time resolution (s) of the model, for the communication-point tolerance.
    fn time_resolution(&self) -> f64;
    /// Advance from t to t+h. Inputs are checked first: NaN/Inf are refused with
    /// `StepError::Error` without touching the state.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError>;
    /// Append the dynamic state (not the parameters and inputs) as little-endian bytes.
    fn save_state(&self, w: &mut Vec<u8>);
    /// Restore what `save_state` wrote; parameters have been restored already.
    fn load_state(&mut self, r: &mut state_io::Reader) -> Result<(), String>;

    /// Are there events for [`Model::drain_events`]? Checked after every step; a model that
    /// raises events answers cheaply (the default, true, always drains).
    fn has_events(&self) -> bool {
        true
    }

    /// Hand over the events raised since the last call (the glue logs them after each step).
    fn drain_events(&mut self, _sink: &mut dyn FnMut(ModelEvent)) {}

    /// Variables an output's initial value depends on (ModelStructure/InitialUnknowns).
    fn initial_dependencies(_output: &str) -> &'static [&'static str] {
        &[]
    }

    /// The GUID: a hash of the variable table.
    ///
    /// Computed on each call (a few µs; only Instantiate and the FMU-state serialisation need it):
    /// a cached copy in a static would stay allocated after the library is unloaded.
    fn guid() -> String {
        var::guid_of(Self::info().model_identifier, Self::vars())
    }

    /// Start value of a variable (its value in the default model).
    fn start_value(v: &Var<Self>) -> f64 {
        (v.get)(&Self::default())
    }
}

/// Find a variable by value reference and access type.
pub fn find_var<M: Model>(vr: u32, ty: AccessType) -> Option<&'static Var<M>> {
    M::vars()
        .iter()
        .find(|v| v.vr == vr && v.ty.access_type() == ty)
}

/// Find a variable by name.
pub fn var_by_name<M: Model>(name: &str) -> Option<&'static Var<M>> {
    M::vars().iter().find(|v| v.name == name)
}

/// Set parameters by name on a model (for tools and profiles): all values are checked and the
/// model validated before anything changes.
pub fn set_by_name<M: Model>(m: &mut M, assignments: &[(&str, f64)]) -> Result<(), String> {
    let mut trial = m.clone();
    for &(name, value) in assignments {
        let v = var_by_name::<M>(name).ok_or_else(|| format!("unknown variable {name}"))?;
        let set = v
            .set
            .ok_or_else(|| format!("{name} is an output and cannot be set"))?;
        v.check_value(value)?;
        set(&mut trial, value);
    }
    trial.validate()?;
    *m = trial;
    Ok(())
}

/// `name=value`, with enumeration items accepted by name.
pub fn parse_assignment<M: Model>(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("--set {s}: expected NAME=VALUE"))?;
    let var =
        var_by_name::<M>(name).ok_or_else(|| format!("--set {s}: unknown variable {name}"))?;
    let v = match (var.ty, value) {
        (VarType::Enumeration(e), v) if e.value_of(v).is_some() => e.value_of(v).unwrap() as f64,
        (VarType::Boolean, "true") => 1.0,
        (VarType::Boolean, "false") => 0.0,
        (_, v) => v
            .parse::<f64>()
            .map_err(|_| format!("--set {s}: {value} is not a number"))?,
    };
    Ok((name.to_string(), v))
}
