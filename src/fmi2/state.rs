//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4) as a table.

use crate::numeric::code::coded_enum;

coded_enum! {
    /// Instance states.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    #[repr(u8)]
    pub enum State {
        Instantiated = 0,
        InitializationMode = 1,
        StepComplete = 2,
        StepFailed = 3,
        StepCanceled = 4,
        Terminated = 5,
        Error = 6,
        Fatal = 7,
    }
}

impl State {
    pub fn name(self) -> &'static str {
        match self {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::StepComplete => "StepComplete",
            State::StepFailed => "StepFailed",
            State::StepCanceled => "StepCanceled",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
        }
    }

    const fn bit(self) -> u8 {
        1 << self as u8
    }
}

/// The functions that take an instance.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    Get,
    Set,
    FmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

const INST: u8 = State::Instantiated.bit();
const INIT: u8 = State::InitializationMode.bit();
const DONE: u8 = State::StepComplete.bit();
const FAIL: u8 = State::StepFailed.bit();
const CANC: u8 = State::StepCanceled.bit();
const TERM: u8 = State::Terminated.bit();
const ERR: u8 = State::Error.bit();
const FATAL: u8 = State::Fatal.bit();

/// Which states each function may be called in.
const TABLE: &[(Func, u8)] = &[
    (
        Func::SetDebugLogging,
        INST | INIT | DONE | FAIL | CANC | TERM | ERR,
    ),
    // Freeing is always allowed, also after a fatal error: the memory must be returned.
    (
        Func::FreeInstance,
        INST | INIT | DONE | FAIL | CANC | TERM | ERR | FATAL,
    ),
    (Func::SetupExperiment, INST),
    (Func::EnterInitializationMode, INST),
    (Func::ExitInitializationMode, INIT),
    (Func::Terminate, DONE | FAIL),
    (Func::Reset, INST | INIT | DONE | FAIL | CANC | TERM | ERR),
    (Func::Get, INIT | DONE | FAIL | CANC | TERM | ERR),
    (Func::Set, INST | INIT | DONE),
    (
        Func::FmuState,
        INST | INIT | DONE | FAIL | CANC | TERM | ERR,
    ),
    (
        Func::GetDirectionalDerivative,
        INIT | DONE | FAIL | CANC | TERM | ERR,
    ),
    (Func::SetRealInputDerivatives, INST | INIT | DONE),
    (
        Func::GetRealOutputDerivatives,
        DONE | FAIL | CANC | TERM | ERR,
    ),
    (Func::DoStep, DONE),
    (Func::CancelStep, 0),
    (Func::GetStatus, DONE | FAIL | CANC | TERM),
];

/// The table's masks indexed by `Func as usize` (built at compile time from TABLE).
const MASKS: [u8; 16] = {
    let mut m = [0u8; 16];
    let mut i = 0;
    while i < TABLE.len() {
        m[TABLE[i].0 as usize] = TABLE[i].1;
        i += 1;
    }
    m
};

/// Is `f` legal in state `s`?
#[inline]
pub fn allowed(f: Func, s: State) -> bool {
    MASKS[f as usize] & s.bit() != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_function_is_in_the_table_once() {
        use Func::*;
        for f in [
            SetDebugLogging,
            FreeInstance,
            SetupExperiment,
            EnterInitializationMode,
            ExitInitializationMode,
            Terminate,
            Reset,
            Get,
            Set,
            FmuState,
            GetDirectionalDerivative,
            SetRealInputDerivatives,
            GetRealOutputDerivatives,
            DoStep,
            CancelStep,
            GetStatus,
        ] {
            assert_eq!(TABLE.iter().filter(|(g, _)| *g == f).count(), 1, "{f:?}");
        }
    }

    #[test]
    fn standard_sequence() {
        assert!(allowed(Func::SetupExperiment, State::Instantiated));
        assert!(!allowed(Func::DoStep, State::Instantiated));
        assert!(!allowed(Func::DoStep, State::InitializationMode));
        assert!(allowed(Func::DoStep, State::StepComplete));
        assert!(!allowed(Func::Set, State::Terminated));
        assert!(allowed(Func::Reset, State::Error));
        assert!(!allowed(Func::Reset, State::Fatal));
        assert!(allowed(Func::FreeInstance, State::Fatal));
        assert!(!allowed(Func::CancelStep, State::StepComplete));
    }
}
