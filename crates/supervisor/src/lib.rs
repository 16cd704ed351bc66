//! The cdpr-guard daemon: break detection, recovery selection and execution over iceoryx2, with an MCAP flight recorder.
#![forbid(unsafe_code)]
