//! Native core of `context-discovery`.
//!
//! Plain Rust, no Python: [`world`] (maps, observation encoding), [`rooms`]
//! (the paper's room generator), [`walk`] (the random walk), [`rng`] (the
//! value-stable generator) and [`counting`] (sparse transition counting).
//! The `python` feature adds [`bindings`], the only module that knows PyO3.
//! `docs/simulation.md` is the exact contract shared with the pure-Python
//! reference.

pub mod counting;
pub mod rng;
pub mod rooms;
pub mod walk;
pub mod world;

#[cfg(feature = "python")]
mod bindings;

use std::fmt;

/// An error the core reports instead of panicking; the bindings turn it into
/// a Python `ValueError` carrying the same message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CoreError(pub String);

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CoreError {}

pub type Result<T> = std::result::Result<T, CoreError>;

/// Build a [`CoreError`] from a format string.
macro_rules! core_err {
    ($($arg:tt)*) => { $crate::CoreError(format!($($arg)*)) };
}
pub(crate) use core_err;
