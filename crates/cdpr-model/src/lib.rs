//! Cable-driven parallel robot model: validated robot descriptions, kinematics, dynamics and a forward simulator.
#![forbid(unsafe_code)]
