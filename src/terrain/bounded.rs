//! Opening a raster (or its `.prj`) with its size bounded: a mission's `terrain.file` is
//! operator input, and a name that resolves to `/dev/zero`, a FIFO or a file bigger than any
//! terrain would otherwise be read until memory runs out. Only regular files are read, at
//! most [`MAX_RASTER_BYTES`] (the limit is also applied while reading, so a file that grows,
//! or a /proc file that reports no size, stops at it too).

use super::raster::RasterError;
use std::io::Read;
use std::path::Path;

/// The largest raster file read: 1 GiB (an ESRI ASCII grid of about 10⁸ heights; the largest
/// raster [`super::raster::MAX_CELLS`] allows is refused by its header before this).
pub const MAX_RASTER_BYTES: u64 = 1 << 30;
/// The largest `.prj` (WKT) read: 1 MiB.
pub const MAX_PRJ_BYTES: u64 = 1 << 20;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RasterError + '_ {
    move |source| RasterError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Open `path` for reading if it is a regular file (symlinks followed) of at most `max`
/// bytes; the file and its length.
pub fn open_file(path: &Path, max: u64) -> Result<(std::fs::File, u64), RasterError> {
    let file = std::fs::File::open(path).map_err(io(path))?;
    let meta = file.metadata().map_err(io(path))?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a directory"
        } else {
            "a device, FIFO or socket"
        };
        return Err(RasterError::NotAFile {
            path: path.to_path_buf(),
            kind,
        });
    }
    if meta.len() > max {
        return Err(RasterError::TooLarge {
            path: path.to_path_buf(),
            bytes: meta.len(),
            max,
        });
    }
    Ok((file, meta.len()))
}

/// Read all of `path` (a regular file of at most `max` bytes) as bytes.
pub fn read(path: &Path, max: u64) -> Result<Vec<u8>, RasterError> {
    let (file, len) = open_file(path, max)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(io(path))?;
    if bytes.len() as u64 > max {
        return Err(RasterError::TooLarge {
            path: path.to_path_buf(),
            bytes: bytes.len() as u64,
            max,
        });
    }
    Ok(bytes)
}

/// [`read`] as UTF-8 text.
pub fn read_text(path: &Path, max: u64) -> Result<String, RasterError> {
    String::from_utf8(read(path, max)?).map_err(|e| {
        io(path)(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to()),
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_and_directories_are_refused_before_a_byte_is_read() {
        let e = read(Path::new("/dev/zero"), MAX_RASTER_BYTES).unwrap_err();
        assert!(
            e.to_string()
                .contains("/dev/zero is a device, FIFO or socket"),
            "{e}"
        );
        let dir = tempfile::tempdir().unwrap();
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
