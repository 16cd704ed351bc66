//! Linear recovery after a cable failure: connecting path and straight-line braking driven by the WEC.
#![forbid(unsafe_code)]
