//! Wrench Exertion Capability by hyperplane shifting on the wrench zonotope, tension distribution, and a clarabel LP baseline.
#![forbid(unsafe_code)]
