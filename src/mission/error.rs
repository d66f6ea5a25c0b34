//! Why a mission file was refused. Every message names the file, the key and what was
//! expected, with the line and column where the TOML shows them.

use crate::terrain::RasterError;
use std::fmt;
use std::path::PathBuf;

/// A 1-based line and column in a mission file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl Location {
    /// The line and column (counted in characters) of byte offset `at` in `text`.
    pub fn of_offset(text: &str, at: usize) -> Self {
        let mut at = at.min(text.len());
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let before = &text[..at];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = before[line_start..].chars().count() + 1;
        Location { line, column }
    }
}

/// `path` or `path:line:column`.
struct Place<'a>(&'a PathBuf, &'a Option<Location>);

impl fmt::Display for Place<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.1 {
            Some(l) => write!(f, "{}:{}:{}", self.0.display(), l.line, l.column),
            None => write!(f, "{}", self.0.display()),
        }
    }
}

/// A mission file that cannot be used. All of these are bad input (the CLI exits with 2).
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// The file cannot be read.
    #[error("cannot read mission {}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Not TOML, a value of the wrong type, a missing or an unknown key (toml's own message,
    /// which names the key).
    #[error("{}: {message}", Place(path, location))]
    Toml {
        path: PathBuf,
        location: Option<Location>,
        message: String,
    },
    /// A value that parses but is not acceptable.
    #[error("{}: `{key}` {found}, expected {expected}", Place(path, location))]
    Invalid {
        path: PathBuf,
        location: Option<Location>,
        /// Dotted key, e.g. `grid.psi.n` or `starts[1].x`.
        key: String,
        /// What the file says, e.g. "is 0".
        found: String,
        expected: String,
    },
    /// The raster named by `terrain.file` cannot be read, or does not cover the area plus
    /// the gradient stencil margin.
    #[error("{}: `{key}`: {source}", Place(path, location))]
    Raster {
        path: PathBuf,
        location: Option<Location>,
        key: String,
        #[source]
        source: Box<RasterError>,
    },
    /// Planning it would need more memory than the budget, or more steps than a plan may
    /// take ([`super::budget`]); the refusal names the keys that make it so.
    #[error("{}: {refusal}", path.display())]
    Budget {
        path: PathBuf,
        refusal: Box<super::budget::Refusal>,
    },
}

impl MissionError {
    /// The dotted key the error is about, when there is one.
    pub fn key(&self) -> Option<&str> {
        match self {
            MissionError::Invalid { key, .. } | MissionError::Raster { key, .. } => Some(key),
            _ => None,
        }
    }

    /// Where in the file the error is, when known.
    pub fn location(&self) -> Option<Location> {
        match self {
            MissionError::Io { .. } | MissionError::Budget { .. } => None,
            MissionError::Toml { location, .. }
            | MissionError::Invalid { location, .. }
            | MissionError::Raster { location, .. } => *location,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_become_lines_and_columns() {
        let t = "a = 1\nbé = 2\n";
        assert_eq!(Location::of_offset(t, 0), Location { line: 1, column: 1 });
        assert_eq!(Location::of_offset(t, 6), Location { line: 2, column: 1 });
        // 'é' is two bytes; the `=` after it is the fourth character of line 2.
        assert_eq!(Location::of_offset(t, 10), Location { line: 2, column: 4 });
        assert_eq!(Location::of_offset(t, 999).line, 3);
    }
}
