//! The one error type of the core: bad input, described so a user can find it.
//!
//! The one policy for a poisoned lock (a thread panicked holding it): where what it guards
//! is always whole, because a panic cannot leave it half-written (the pre-integration
//! table, replaced in one assignment once built; the face neighbours' exceptions, pushed
//! one finished entry at a time), its value is taken back (`PoisonError::into_inner`) and
//! the work carries on; where a panic can leave it half-built (a method's structures kept
//! with the mesh, `render::lock`), taking it is an `InputError` asking for the mesh again.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub struct InputError(pub String);

impl InputError {
    pub fn new(msg: impl Into<String>) -> InputError {
        InputError(msg.into())
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

pub type Result<T> = std::result::Result<T, InputError>;

/// The one of `all` that `name_of` calls `name`, or an error naming every choice: a list
/// of options (`Method::ALL`, `Integration::ALL`) is written once and parsed, named and
/// listed from there.
pub fn parse_name<T: Copy>(
    what: &str,
    name: &str,
    all: &[T],
    name_of: fn(T) -> &'static str,
) -> Result<T> {
    all.iter()
        .copied()
        .find(|&x| name_of(x) == name)
        .ok_or_else(|| {
            let choices: Vec<String> = all.iter().map(|&x| format!("{:?}", name_of(x))).collect();
            InputError::new(format!(
                "unknown {what} {name:?}: choose one of {}",
                choices.join(", ")
            ))
        })
}
