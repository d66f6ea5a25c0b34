//! Mission files: raw TOML structs ([`raw`]) checked into a validated [`Mission`]
//! ([`check`]), the raw → checked pattern of ripgrep's flags. Every error ([`MissionError`])
//! names the file, the key and what was expected. `mission/README.md` documents every key.

pub mod budget;
pub mod check;
mod checker;
pub mod digest;
pub mod error;
pub mod obstacle;
pub mod raw;
mod rewards;
pub mod site;
mod text;
mod validated;
mod vehicle;
pub mod vehicle_file;

pub use error::{Location, MissionError};
pub use obstacle::Obstacle;
pub use rewards::{Rewards, SteepRule};
pub use site::Site;
pub use validated::{FlowGround, Mission, Start};
pub use vehicle::{Vehicle, MAX_SWAY_PER_YAW_RATE, MAX_YAW_LAG_S};

use std::path::Path;
use text::read_text;

/// Reads and validates a mission file (a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`]) within the default memory budget
/// ([`budget::DEFAULT_MAX_MEMORY`]).
pub fn load(path: &Path) -> Result<Mission, MissionError> {
    load_within(path, budget::DEFAULT_MAX_MEMORY)
}

/// [`load`] within a memory budget of `max_memory` bytes: a mission whose plan would need
/// more ([`budget`]) is refused before its terrain is read.
pub fn load_within(path: &Path, max_memory: u64) -> Result<Mission, MissionError> {
    parse_within(&read_text(path)?, path, max_memory)
}

/// Parses and validates the text of a mission file within the default memory budget.
/// `origin` is the file's path: it names the file in messages and anchors a relative
/// `terrain.file`.
pub fn parse(text: &str, origin: &Path) -> Result<Mission, MissionError> {
    parse_within(text, origin, budget::DEFAULT_MAX_MEMORY)
}

/// [`parse`] within a memory budget of `max_memory` bytes.
pub fn parse_within(text: &str, origin: &Path, max_memory: u64) -> Result<Mission, MissionError> {
    let raw: raw::RawMission = toml::from_str(text).map_err(|e| MissionError::Toml {
        path: origin.to_path_buf(),
        location: e.span().map(|s| Location::of_offset(text, s.start)),
        message: e.message().trim_end().to_string(),
    })?;
    check::check(raw, text, origin, max_memory)
}

#[cfg(test)]
pub(crate) mod tests;
