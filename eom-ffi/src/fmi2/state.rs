//! FMI 2.0's Co-Simulation state machine (§4.2.4): which call a host may make in which state.
//!
//! An instance is made `Instantiated`; `fmi2EnterInitializationMode` and
//! `fmi2ExitInitializationMode` take it through `Initialization` to `StepComplete`, where it
//! steps; `fmi2Terminate` ends the run (`Terminated`), `fmi2Reset` starts again. A call that
//! fails puts the instance in `Error`, a panic in `Fatal`, a cancelled step in `StepCanceled`.
//! A call out of order answers `fmi2Error` with a message naming the call and the state, and
//! leaves the state as it was.
//!
//! `StepInProgress` lasts while `fmi2DoStep` runs. This FMU's steps are synchronous, so a host
//! that follows the standard never sees it; `fmi2CancelStep` from another thread during a step
//! is what it is for (docs/hosts.md).

/// Where an instance is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum State {
    /// Made; parameters and inputs may be set.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`: parameters and
    /// inputs may be set, outputs read.
    Initialization,
    /// Initialized, or after a step that finished: inputs may be set, outputs read, a step made.
    StepComplete,
    /// A step is running (another thread may cancel it).
    StepInProgress,
    /// A step was cancelled: outputs may be read; then reset or free.
    StepCanceled,
    /// After `fmi2Terminate`: outputs may be read; then reset or free.
    Terminated,
    /// A call failed: outputs may be read; then reset or free.
    Error,
    /// A panic inside the FMU (a bug): only free.
    Fatal,
}

/// The calls whose order the state machine sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// `fmi2SetupExperiment`.
    SetupExperiment,
    /// `fmi2EnterInitializationMode`.
    EnterInitializationMode,
    /// `fmi2ExitInitializationMode`.
    ExitInitializationMode,
    /// `fmi2Terminate`.
    Terminate,
    /// `fmi2Reset`.
    Reset,
    /// `fmi2GetReal`, `fmi2GetBoolean` and the other gets.
    Get,
    /// `fmi2SetReal`, `fmi2SetBoolean` and the other sets.
    Set,
    /// `fmi2DoStep`.
    DoStep,
    /// `fmi2SetDebugLogging` and the calls this FMU does not offer.
    Other,
}

impl Call {
    /// Whether the call may be made in `state` (FMI 2.0, the table of §4.2.4; `StepFailed`,
    /// which only a step answering `fmi2Discard` enters, does not occur here).
    pub fn allowed_in(self, state: State) -> bool {
        use State::*;
        match self {
            Call::SetupExperiment | Call::EnterInitializationMode => state == Instantiated,
            Call::ExitInitializationMode => state == Initialization,
            Call::Terminate => state == StepComplete,
            Call::DoStep => state == StepComplete,
            Call::Set => matches!(state, Instantiated | Initialization | StepComplete),
            Call::Get => matches!(
                state,
                Initialization | StepComplete | StepCanceled | Terminated | Error
            ),
            Call::Reset | Call::Other => !matches!(state, StepInProgress | Fatal),
        }
    }

    /// What to do instead, for the message of a call out of order.
    pub fn hint(self, state: State) -> &'static str {
        match (self, state) {
            (Call::Get, State::Instantiated) => {
                "values are read from fmi2EnterInitializationMode on"
            }
            (Call::DoStep, State::Instantiated | State::Initialization) => {
                "call fmi2EnterInitializationMode and fmi2ExitInitializationMode first"
            }
            (_, State::Fatal) => "only fmi2FreeInstance is allowed after a fatal error",
            (_, State::StepInProgress) => "a step is running",
            (_, State::Error | State::StepCanceled | State::Terminated) => {
                "call fmi2Reset to start again"
            }
            _ => "see FMI 2.0 §4.2.4",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rows of the standard's table that hosts trip over: stepping before initialization
    /// or after termination, reading before initialization, setting after termination; and
    /// the ordinary sequence is allowed call by call.
    #[test]
    fn the_tables_rows() {
        use State::*;
        assert!(!Call::DoStep.allowed_in(Instantiated));
        assert!(!Call::DoStep.allowed_in(Initialization));
        assert!(!Call::DoStep.allowed_in(Terminated));
        assert!(!Call::DoStep.allowed_in(StepCanceled));
        assert!(!Call::Get.allowed_in(Instantiated));
        assert!(!Call::Set.allowed_in(Terminated));
        assert!(!Call::Set.allowed_in(Error));
        assert!(!Call::Terminate.allowed_in(Instantiated));
        assert!(!Call::Reset.allowed_in(Fatal));
        let sequence = [
            (Call::Set, Instantiated),
            (Call::SetupExperiment, Instantiated),
            (Call::EnterInitializationMode, Instantiated),
            (Call::Set, Initialization),
            (Call::Get, Initialization),
            (Call::ExitInitializationMode, Initialization),
            (Call::Set, StepComplete),
            (Call::DoStep, StepComplete),
            (Call::Get, StepComplete),
            (Call::Terminate, StepComplete),
            (Call::Get, Terminated),
            (Call::Reset, Terminated),
            (Call::Get, Error),
            (Call::Reset, Error),
        ];
        for (call, state) in sequence {
            assert!(call.allowed_in(state), "{call:?} in {state:?}");
        }
    }
}
