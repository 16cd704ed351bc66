//! Forward kinematics: closed form (m = n point masses), Levenberg-Marquardt
//! least squares, and leave-one-out consistency residuals.

mod closed;
mod lm;
mod loo;

pub use closed::{ClosedFormFk, FkStatus, closed_form_fk};
pub use lm::{LmOptions, LmReport, LmSolver};
pub use loo::{LeaveOneOut, LeaveOneOutSolver};
