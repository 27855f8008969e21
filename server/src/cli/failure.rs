//! Why a command failed, and its exit status: 2 for a bad document or argument (one line naming
//! the field), 1 for a failure of a valid one.

use eom_core::analysis::compare::CompareError;
use eom_core::analysis::danger::DangerZoneError;
use eom_core::document::problems::InvalidDocument;
use eom_core::solve::simulate::SimulationError;

/// A failure with its exit code.
#[derive(Debug)]
pub struct Failure {
    /// 2: invalid input; 1: anything else.
    pub code: u8,
    /// The one-line message.
    pub message: String,
}

impl Failure {
    /// An invalid input (exit 2).
    pub(crate) fn invalid(message: String) -> Self {
        Failure { code: 2, message }
    }
}

impl From<anyhow::Error> for Failure {
    fn from(e: anyhow::Error) -> Self {
        Failure {
            code: 1,
            message: format!("{e:#}"),
        }
    }
}

impl From<InvalidDocument> for Failure {
    fn from(e: InvalidDocument) -> Self {
        Failure {
            code: 2,
            message: format!("invalid document: {e}"),
        }
    }
}

impl From<SimulationError> for Failure {
    fn from(e: SimulationError) -> Self {
        match e {
            SimulationError::Invalid(e) => e.into(),
            SimulationError::Solve(e) => Failure {
                code: 1,
                message: format!("simulation failed: {e}"),
            },
        }
    }
}

impl From<CompareError> for Failure {
    fn from(e: CompareError) -> Self {
        match e {
            CompareError::Invalid(e) => e.into(),
            CompareError::Simulation { .. }
            | CompareError::Cancelled
            | CompareError::NonFinite(_) => Failure {
                code: 1,
                message: format!("comparison failed: {e}"),
            },
        }
    }
}

impl From<eom_core::analysis::tank::TankError> for Failure {
    fn from(e: eom_core::analysis::tank::TankError) -> Self {
        match e {
            eom_core::analysis::tank::TankError::Invalid(e) => e.into(),
            other => Failure {
                code: 1,
                message: format!("tank analysis failed: {other}"),
            },
        }
    }
}

impl From<eom_core::analysis::stability::StabilityError> for Failure {
    fn from(e: eom_core::analysis::stability::StabilityError) -> Self {
        match e {
            eom_core::analysis::stability::StabilityError::Invalid(e) => e.into(),
            other => Failure {
                code: 1,
                message: format!("stability analysis failed: {other}"),
            },
        }
    }
}

impl From<DangerZoneError> for Failure {
    fn from(e: DangerZoneError) -> Self {
        match e {
            DangerZoneError::Invalid(e) => e.into(),
            other => Failure {
                code: 1,
                message: format!("danger-zone analysis failed: {other}"),
            },
        }
    }
}
