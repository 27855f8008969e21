//! The adapter between the model and the integrators: every [`Plant`] (the multibody
//! [`crate::model::dynamics::Dynamics`], the integrated formulation) is an [`OdeSystem`], its
//! [`DynamicsError`](crate::model::dynamics::DynamicsError) carried typed into
//! [`SolveError::Dynamics`] with the time it arose at.

use crate::model::dynamics::Plant;
use crate::solve::integrate::{OdeSystem, SolveError};

impl<P: Plant> OdeSystem for P {
    fn dim(&self) -> usize {
        Plant::dim(self)
    }

    fn dynamic_dim(&self) -> usize {
        Plant::dynamic_dim(self)
    }

    fn rhs(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), SolveError> {
        self.eval(t, x, dx)
            .map_err(|error| SolveError::Dynamics { t, error })
    }

    fn project(&self, x: &mut [f64]) {
        Plant::project(self, x);
    }

    fn recentre(&mut self, x: &mut [f64]) -> bool {
        Plant::recentre(self, x)
    }

    fn sample(&mut self, t: f64, x: &[f64]) -> bool {
        Plant::sample(self, t, x)
    }

    fn next_kink(&self, t: f64) -> Option<f64> {
        Plant::next_kink(self, t)
    }
}
