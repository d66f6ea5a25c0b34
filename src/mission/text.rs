//! The text of a mission or vehicle file, read within the size bound, or the error naming
//! the file. Its own file because the mission's loader and the vehicle file's both read
//! through it, and the one sits above the other.

use super::error::MissionError;
use std::path::Path;

/// The text of a mission or vehicle file: a regular file of at most
/// [`crate::bounded_file::MAX_TEXT_BYTES`].
pub(crate) fn read_text(path: &Path) -> Result<String, MissionError> {
    crate::bounded_file::read_text(path, crate::bounded_file::MAX_TEXT_BYTES).map_err(|e| {
        MissionError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        }
    })
}
