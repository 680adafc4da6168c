//! Native core of `context-discovery`.
//!
//! Plain Rust, no Python: [`world`] (maps, observation encoding), [`rooms`]
//! (the paper's room generator), [`walk`] (the random walk, one walker or
//! several on native threads), [`rng`] (the
//! value-stable generator), [`counting`] (sparse transition counting),
//! [`chain`] (the hierarchy's levels: transform chain and fit-side step),
//! [`kmeans`] (k-means of a level's spectral embedding),
//! [`tracking`] (the chain step by step, with a state saved as bytes),
//! [`labels`] (rare-node label propagation), [`sticky`] (the context
//! layer's hidden chain: forward-backward and filtering) and [`alloc`] (fallible,
//! guarded allocation of every table whose size depends on the input).
//! The `python` feature adds [`bindings`], the only module that knows PyO3
//! (one file per domain of the core, thin wrappers).
//! `docs/simulation.md` is the exact contract shared with the pure-Python
//! reference.

pub mod alloc;
pub mod chain;
pub mod counting;
pub mod kmeans;
pub mod labels;
pub mod rng;
pub mod rooms;
pub mod sticky;
pub mod tracking;
pub mod walk;
pub mod world;

#[cfg(feature = "python")]
mod bindings;

use std::fmt;

/// The largest side of a map: positions are stored as `i16`.
pub const MAX_SIDE: usize = i16::MAX as usize;

/// An error the core reports instead of panicking. Each variant names the
/// kind of error; the bindings map each onto one Python class of
/// `context_discovery.errors`. Messages are one user-facing line naming the
/// argument and the bad value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CoreError {
    /// A parameter's value is out of range or unknown.
    InvalidParameter(String),
    /// A symbol sequence, episode mask, node sequence or pair table is malformed.
    Sequence(String),
    /// A map, start, room specification or a room that cannot be furnished.
    World(String),
    /// An allocation that cannot be had: `bytes` bytes for `what`.
    Capacity { what: String, bytes: u128 },
    /// An input array was changed (by another thread) while a call read it.
    InputChanged(String),
    /// A bug: a panic caught at the boundary.
    Internal(String),
}

impl CoreError {
    /// The message without the kind.
    pub fn message(&self) -> String {
        self.to_string()
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidParameter(m)
            | Self::Sequence(m)
            | Self::World(m)
            | Self::InputChanged(m)
            | Self::Internal(m) => f.write_str(m),
            Self::Capacity { what, bytes } => write!(
                f,
                "cannot allocate {what}: {bytes} bytes ({:.1} GiB) is more memory than is available",
                *bytes as f64 / (1u64 << 30) as f64
            ),
        }
    }
}

impl std::error::Error for CoreError {}

pub type Result<T> = std::result::Result<T, CoreError>;

/// Build a [`CoreError`] of the given kind from a format string:
/// `core_err!(World, "...", args)`.
macro_rules! core_err {
    ($kind:ident, $($arg:tt)*) => { $crate::CoreError::$kind(format!($($arg)*)) };
}
pub(crate) use core_err;

/// Run `f`, turning a panic into [`CoreError::Internal`]: the last line of
/// defence of every routine the bindings run with the interpreter released.
pub fn catch_panic<T>(f: impl FnOnce() -> Result<T>) -> Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(CoreError::Internal(format!(
                "internal error in the native core (please report it): {what}"
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panics_become_internal_errors() {
        let err = catch_panic::<()>(|| panic!("boom")).unwrap_err();
        assert!(
            matches!(&err, CoreError::Internal(m) if m.contains("boom")),
            "{err}"
        );
        assert_eq!(catch_panic(|| Ok(3)), Ok(3));
    }

    #[test]
    fn capacity_message_names_what_and_bytes() {
        let err = CoreError::Capacity {
            what: "the cell table".into(),
            bytes: 3 << 30,
        };
        let text = err.to_string();
        assert!(
            text.contains("the cell table") && text.contains("3221225472"),
            "{text}"
        );
    }
}
