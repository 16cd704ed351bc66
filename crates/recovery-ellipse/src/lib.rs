//! Elliptical natural-frequency recovery after a cable failure, with landing-point selection and exact verification.
#![forbid(unsafe_code)]
