//! How a long computation is interrupted (a Ctrl-C from Python, a deadline): the check it calls
//! and how often. A leaf, shared by the batched stepping ([`crate::batch`]) and the closed-loop
//! simulator ([`crate::control::simulate_interruptible`]).

/// The interrupt check of a long computation: called on the calling thread about every
/// [`POLL_INTERVAL`]; returning true stops it with [`crate::AuvError::Interrupted`].
pub type InterruptCheck<'a> = &'a (dyn Fn() -> bool + Sync);

/// How often a long computation calls its [`InterruptCheck`] (at most; the clock is read
/// every [`POLL_WORK`] env-steps).
pub const POLL_INTERVAL: std::time::Duration = std::time::Duration::from_millis(20);

/// Env-steps between two readings of the clock by an interruptible computation (about 0.2 ms
/// of stepping).
pub const POLL_WORK: usize = 4096;
