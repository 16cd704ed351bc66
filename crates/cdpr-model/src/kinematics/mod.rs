//! Inverse and velocity kinematics (thesis 2.1, 6.1-6.21).

mod ik;
mod jacobian;

pub use ik::{IkStatus, Kinematics, MIN_LENGTH_M};
pub use jacobian::{
    Jacobian, length_rates, lengths_from_pulley_angles, pulley_angles_from_lengths,
    twist_from_length_rates,
};
pub(crate) use jacobian::{check_out, split_twist};
