//! Opening a raster (or its `.prj`) with its size bounded ([`crate::bounded_file`]): a
//! mission's `terrain.file` is operator input, and a name that resolves to `/dev/zero`, a
//! FIFO or a file bigger than any terrain would otherwise block or be read until memory runs
//! out. Only regular files are read, at most [`MAX_RASTER_BYTES`] (the limit is also applied
//! while reading, so a file that grows, or a /proc file that reports no size, stops at it too).

use super::raster_error::RasterError;
use crate::bounded_file::{self, FileError};
use std::path::Path;

/// The largest raster file read: 1 GiB (an ESRI ASCII grid of about 10⁸ heights; the largest
/// raster [`super::raster::MAX_CELLS`] allows is refused by its header before this).
pub const MAX_RASTER_BYTES: u64 = 1 << 30;
/// The largest `.prj` (WKT) read: 1 MiB.
pub const MAX_PRJ_BYTES: u64 = 1 << 20;

/// The raster error of a bounded read of `path`.
fn raster_error(path: &Path) -> impl FnOnce(FileError) -> RasterError + '_ {
    move |e| match e {
        FileError::Io(source) => RasterError::Io {
            path: path.to_path_buf(),
            source,
        },
        FileError::NotAFile { kind } => RasterError::NotAFile {
            path: path.to_path_buf(),
            kind,
        },
        FileError::TooLarge { bytes, max } => RasterError::TooLarge {
            path: path.to_path_buf(),
            bytes,
            max,
        },
        e @ FileError::NotText { .. } => RasterError::Io {
            path: path.to_path_buf(),
            source: e.into(),
        },
    }
}

/// Open `path` for reading if it is a regular file (symlinks followed) of at most `max`
/// bytes; the file and its length.
pub fn open_file(path: &Path, max: u64) -> Result<(std::fs::File, u64), RasterError> {
    bounded_file::open(path, max).map_err(raster_error(path))
}

/// Read all of `path` (a regular file of at most `max` bytes) as bytes.
pub fn read(path: &Path, max: u64) -> Result<Vec<u8>, RasterError> {
    bounded_file::read(path, max).map_err(raster_error(path))
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, max: u64) -> Result<String, RasterError> {
    bounded_file::read_text(path, max).map_err(raster_error(path))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bounded_file::testing::{fifo, within_deadline};

    #[test]
    fn devices_fifos_and_directories_are_refused_before_a_byte_is_read() {
        let e = within_deadline(|| read(Path::new("/dev/zero"), MAX_RASTER_BYTES).unwrap_err())
            .expect("reading /dev/zero did not stop");
        assert!(
            e.to_string().contains("/dev/zero is a device, expected"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
        let f = fifo(dir.path(), "hills.tif");
        let e = within_deadline(move || {
            crate::terrain::geotiff::header_file(&f)
                .unwrap_err()
                .to_string()
        })
        .expect("opening a FIFO blocked");
        assert!(e.contains("hills.tif is a FIFO, expected"), "{e}");
        let e = read(dir.path(), MAX_RASTER_BYTES).unwrap_err();
        assert!(e.to_string().contains("is a directory"), "{e}");
    }

    #[test]
    fn a_file_over_the_limit_is_refused_and_one_at_it_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.asc");
        std::fs::write(&p, vec![b'1'; 100]).unwrap();
        assert_eq!(read(&p, 100).unwrap().len(), 100);
        let e = read_text(&p, 99).unwrap_err().to_string();
        assert!(e.contains("100 bytes, expected at most 99 bytes"), "{e}");
        // A sparse file as large as the real limit costs no disk and is refused by its size.
        let f = std::fs::File::create(&p).unwrap();
        f.set_len(MAX_RASTER_BYTES + 1).unwrap();
        let e = read(&p, MAX_RASTER_BYTES).unwrap_err().to_string();
        assert!(e.contains("expected at most 1073741824 bytes"), "{e}");
    }
}
