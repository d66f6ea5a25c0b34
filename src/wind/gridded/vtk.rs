//! Legacy VTK `STRUCTURED_POINTS` files for wind fields, ASCII or binary (ParaView opens both).
//!
//! # Format
//! ```text
//! # vtk DataFile Version 3.0
//! leeway wind field (ENU: x east, y north, z up; m, m/s)
//! ASCII                      (or BINARY)
//! DATASET STRUCTURED_POINTS
//! DIMENSIONS n_east n_north n_height
//! ORIGIN east0 north0 height0
//! SPACING d_east d_north d_height
//! POINT_DATA n_east*n_north*n_height
//! VECTORS wind double        (or float)
//! v_east v_north v_up        (one point per line in ASCII, x fastest, then y, then z)
//! ```
//! Coordinates are ENU, the right-handed frame CFD tools and ParaView expect: file `x` is east
//! (our `y`), file `y` is north (our `x`), `z` is the height above the terrain datum (absolute,
//! not above ground). The vectors are the velocity of the air (towards) in the same ENU axes.
//! BINARY data are big-endian IEEE floats (`float` 4 bytes or `double` 8 bytes) right after the
//! newline of the `VECTORS` line, as the legacy format specifies. Anything after the vectors is
//! ignored. `ASPECT_RATIO` is accepted as the old name of `SPACING`.

use super::{WindError, WindGrid};
use std::path::Path;

/// How to encode the data section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    /// Big-endian `double`.
    Binary,
    /// Big-endian `float`: half the size, ample for winds (7 significant digits); the bundled
    /// CFD field uses it.
    BinaryFloat,
}

/// The largest wind-field file read: 1 GiB (about 9·10⁷ points as big-endian floats; held
/// as `f64`, twice that in memory). A larger field must be cropped or coarsened.
pub const MAX_FIELD_BYTES: u64 = 1 << 30;

/// Read a wind field from a VTK file: a regular file of at most [`MAX_FIELD_BYTES`] (a FIFO,
/// a device or a directory is refused by name before a byte is read;
/// [`crate::bounded_file`]).
pub fn read(path: &Path) -> Result<WindGrid, WindError> {
    let name = path.display().to_string();
    let bytes = crate::bounded_file::read(path, MAX_FIELD_BYTES).map_err(|e| WindError::Io {
        path: name.clone(),
        source: e.into(),
    })?;
    parse(&bytes, &name)
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    /// The next line (without its newline), and advance; `None` at the end.
    fn next_line(&mut self) -> Option<String> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let text = String::from_utf8_lossy(&rest[..end]).trim().to_string();
        self.pos += (end + 1).min(rest.len());
        self.line += 1;
        Some(text)
    }

    /// The next non-blank line.
    fn next_content(&mut self) -> Option<String> {
        loop {
            let l = self.next_line()?;
            if !l.is_empty() {
                return Some(l);
            }
        }
    }
}

/// Parse a VTK wind field from bytes; `name` is used in messages.
pub fn parse(bytes: &[u8], name: &str) -> Result<WindGrid, WindError> {
    let mut c = Cursor {
        bytes,
        pos: 0,
        line: 0,
    };
    let err = |line: usize, message: String| WindError::Vtk {
        path: name.to_string(),
        line,
        message,
    };
    let first = c.next_line().unwrap_or_default();
    if !first.starts_with("# vtk DataFile Version") {
        return Err(err(
            1,
            format!(
                "expected `# vtk DataFile Version x.x`, found `{}`",
                short(&first)
            ),
        ));
    }
    c.next_line()
        .ok_or_else(|| err(2, "expected a title line, found the end of the file".into()))?;
    let enc_line = c.next_line().ok_or_else(|| {
        err(
            3,
            "expected ASCII or BINARY, found the end of the file".into(),
        )
    })?;
    let encoding = match enc_line.to_ascii_uppercase().as_str() {
        "ASCII" => Encoding::Ascii,
        "BINARY" => Encoding::Binary,
        _ => {
            return Err(err(
                3,
                format!("expected ASCII or BINARY, found `{}`", short(&enc_line)),
            ))
        }
    };
    let ds = c.next_content().unwrap_or_default();
    let ds_words: Vec<&str> = ds.split_whitespace().collect();
    if ds_words.len() != 2 || !ds_words[0].eq_ignore_ascii_case("DATASET") {
        return Err(err(
            c.line,
            format!(
                "expected `DATASET STRUCTURED_POINTS`, found `{}`",
                short(&ds)
            ),
        ));
    }
    if !ds_words[1].eq_ignore_ascii_case("STRUCTURED_POINTS") {
        return Err(err(
            c.line,
            format!(
                "dataset `{}` is not supported; expected STRUCTURED_POINTS",
                ds_words[1]
            ),
        ));
    }
    let mut dims: Option<[usize; 3]> = None;
    let mut origin: Option<[f64; 3]> = None;
    let mut spacing: Option<[f64; 3]> = None;
    let npoints: usize;
    loop {
        let l = c.next_content().ok_or_else(|| {
            err(
                c.line,
                "expected POINT_DATA, found the end of the file".into(),
            )
        })?;
        let words: Vec<&str> = l.split_whitespace().collect();
        let key = words[0].to_ascii_uppercase();
        let three_f64 = |line: usize| -> Result<[f64; 3], WindError> {
            if words.len() != 4 {
                return Err(err(
                    line,
                    format!("{key} needs three numbers, found `{}`", short(&l)),
                ));
            }
            let mut v = [0.0; 3];
            for (k, w) in words[1..].iter().enumerate() {
                v[k] = w
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(line, format!("{key}: `{w}` is not a finite number")))?;
            }
            Ok(v)
        };
        match key.as_str() {
            "DIMENSIONS" => {
                let v = three_f64(c.line)?;
                let mut d = [0usize; 3];
                for k in 0..3 {
                    if v[k] < 2.0 || v[k].fract() != 0.0 || v[k] > 1e7 {
                        return Err(err(c.line, format!("DIMENSIONS must be whole numbers >= 2 (trilinear interpolation needs two points per axis), found `{}`", short(&l))));
                    }
                    d[k] = v[k] as usize;
                }
                dims = Some(d);
            }
            "ORIGIN" => origin = Some(three_f64(c.line)?),
            "SPACING" | "ASPECT_RATIO" => {
                let v = three_f64(c.line)?;
                if v.iter().any(|&s| s <= 0.0) {
                    return Err(err(
                        c.line,
                        format!("{key} must be positive, found `{}`", short(&l)),
                    ));
                }
                spacing = Some(v);
            }
            "POINT_DATA" => {
                let d = dims.ok_or_else(|| err(c.line, "POINT_DATA before DIMENSIONS".into()))?;
                let n: usize = words.get(1).and_then(|w| w.parse().ok()).ok_or_else(|| {
                    err(
                        c.line,
                        format!("POINT_DATA needs a count, found `{}`", short(&l)),
                    )
                })?;
                // Each axis is at most 1e7, so the product can overflow: checked, and kept
                // small enough that 3 components of 8 bytes each still fit a usize.
                let points = d[0]
                    .checked_mul(d[1])
                    .and_then(|p| p.checked_mul(d[2]))
                    .filter(|p| *p <= usize::MAX / 24)
                    .ok_or_else(|| {
                        err(
                            c.line,
                            format!(
                                "DIMENSIONS {} x {} x {} is too many points",
                                d[0], d[1], d[2]
                            ),
                        )
                    })?;
                if n != points {
                    return Err(err(
                        c.line,
                        format!(
                            "POINT_DATA {n} does not match DIMENSIONS {} x {} x {} = {points}",
                            d[0], d[1], d[2]
                        ),
                    ));
                }
                npoints = n;
                break;
            }
            _ => {
                return Err(err(
                    c.line,
                    format!(
                        "unexpected `{}`; expected DIMENSIONS, ORIGIN, SPACING or POINT_DATA",
                        short(&l)
                    ),
                ))
            }
        }
    }
    let d = dims.expect("checked at POINT_DATA");
    let origin = origin.ok_or_else(|| err(c.line, "ORIGIN is missing".into()))?;
    let spacing = spacing.ok_or_else(|| err(c.line, "SPACING is missing".into()))?;
    let vl = c.next_content().ok_or_else(|| {
        err(
            c.line,
            "expected `VECTORS name float|double`, found the end of the file".into(),
        )
    })?;
    let words: Vec<&str> = vl.split_whitespace().collect();
    if words.len() != 3 || !words[0].eq_ignore_ascii_case("VECTORS") {
        return Err(err(
            c.line,
            format!(
                "expected `VECTORS name float|double` (the wind vectors), found `{}`",
                short(&vl)
            ),
        ));
    }
    let size = match words[2].to_ascii_lowercase().as_str() {
        "float" => 4,
        "double" => 8,
        t => {
            return Err(err(
                c.line,
                format!("vector type `{t}` is not supported; expected float or double"),
            ))
        }
    };
    // Reserve only what the bytes left can hold (a value takes at least 2 bytes in ASCII,
    // 4 in binary): a header must not allocate for data the file does not have.
    let room = bytes.len().saturating_sub(c.pos) / 2 + 1;
    let mut values = Vec::with_capacity((3 * npoints).min(room));
    match encoding {
        Encoding::Ascii => {
            while values.len() < 3 * npoints {
                let l = c.next_line().ok_or_else(|| {
                    err(
                        c.line,
                        format!(
                            "expected {} vector components, found {}",
                            3 * npoints,
                            values.len()
                        ),
                    )
                })?;
                for w in l.split_whitespace() {
                    if values.len() == 3 * npoints {
                        break;
                    }
                    let v = w
                        .parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| {
                            err(c.line, format!("`{}` is not a finite number", short(w)))
                        })?;
                    values.push(v);
                }
            }
        }
        Encoding::Binary | Encoding::BinaryFloat => {
            let need = 3 * npoints * size;
            let rest = &bytes[c.pos.min(bytes.len())..];
            if rest.len() < need {
                return Err(err(
                    c.line + 1,
                    format!(
                        "binary data: expected {need} bytes after the VECTORS line, found {}",
                        rest.len()
                    ),
                ));
            }
            for (k, chunk) in rest[..need].chunks_exact(size).enumerate() {
                let v = if size == 4 {
                    f32::from_be_bytes(chunk.try_into().expect("4 bytes")) as f64
                } else {
                    f64::from_be_bytes(chunk.try_into().expect("8 bytes"))
                };
                if !v.is_finite() {
                    return Err(err(
                        c.line + 1,
                        format!("binary data: value {k} (byte {}) is not finite", k * size),
                    ));
                }
                values.push(v);
            }
        }
    }
    // File (east, north, up) axes → grid (north, east, height).
    let data = values.chunks_exact(3).map(|v| [v[1], v[0], v[2]]).collect();
    Ok(WindGrid {
        origin: [origin[1], origin[0], origin[2]],
        spacing: [spacing[1], spacing[0], spacing[2]],
        dims: [d[1], d[0], d[2]],
        data,
        columns: None,
    })
}

fn short(s: &str) -> String {
    let mut t: String = s.chars().take(60).collect();
    if s.chars().count() > 60 {
        t.push('…');
    }
    t
}

/// The file's bytes for a grid.
pub fn to_bytes(g: &WindGrid, encoding: Encoding) -> Vec<u8> {
    let mut out = Vec::new();
    let enc = match encoding {
        Encoding::Ascii => "ASCII",
        Encoding::Binary | Encoding::BinaryFloat => "BINARY",
    };
    let ty = if encoding == Encoding::BinaryFloat {
        "float"
    } else {
        "double"
    };
    let n = g.data.len();
    let header = format!(
        "# vtk DataFile Version 3.0\nleeway wind field (ENU: x east, y north, z up; m, m/s)\n{enc}\nDATASET STRUCTURED_POINTS\nDIMENSIONS {} {} {}\nORIGIN {:?} {:?} {:?}\nSPACING {:?} {:?} {:?}\nPOINT_DATA {n}\nVECTORS wind {ty}\n",
        g.dims[1], g.dims[0], g.dims[2],
        g.origin[1], g.origin[0], g.origin[2],
        g.spacing[1], g.spacing[0], g.spacing[2],
    );
    out.extend_from_slice(header.as_bytes());
    for v in &g.data {
        let enu = [v[1], v[0], v[2]];
        match encoding {
            Encoding::Ascii => out
                .extend_from_slice(format!("{:?} {:?} {:?}\n", enu[0], enu[1], enu[2]).as_bytes()),
            Encoding::Binary => {
                for c in enu {
                    out.extend_from_slice(&c.to_be_bytes());
                }
            }
            Encoding::BinaryFloat => {
                for c in enu {
                    out.extend_from_slice(&(c as f32).to_be_bytes());
                }
            }
        }
    }
    if encoding != Encoding::Ascii {
        out.push(b'\n');
    }
    out
}

/// Write a grid atomically (a temporary file in the same directory, then renamed).
pub fn write(g: &WindGrid, path: &Path, encoding: Encoding) -> Result<(), WindError> {
    let name = path.display().to_string();
    let werr = |source| WindError::Write {
        path: name.clone(),
        source,
    };
    crate::atomic_file::write(path, &to_bytes(g, encoding)).map_err(werr)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> WindGrid {
        WindGrid::from_fn(
            [-100.0, -50.0, -2.0],
            [10.0, 12.5, 3.0],
            [21, 9, 7],
            |x, y, h| [0.4 + 0.001 * x, -0.002 * y + 1.0 / 3.0, 0.01 * h],
        )
    }

    #[test]
    fn a_fifo_a_device_or_a_directory_as_wind_field_is_refused_without_blocking() {
        use crate::bounded_file::testing::{fifo, within_deadline};
        let dir = tempfile::tempdir().unwrap();
        let f = fifo(dir.path(), "cfd.vtk");
        let e = within_deadline(move || read(&f).unwrap_err().to_string())
            .expect("reading a FIFO wind field blocked");
        assert!(
            e.contains("cfd.vtk: is a FIFO, expected a regular file"),
            "{e}"
        );
        let e = within_deadline(|| read(Path::new("/dev/zero")).unwrap_err().to_string())
            .expect("reading /dev/zero did not stop");
        assert!(e.contains("is a device, expected a regular file"), "{e}");
        let e = read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a directory, expected a regular file"), "{e}");
    }

    #[test]
    fn round_trip_ascii_and_binary_through_a_real_file() {
        let dir = tempfile::tempdir().unwrap();
        let g = grid();
        for enc in [Encoding::Ascii, Encoding::Binary] {
            let p = dir.path().join(format!("w-{enc:?}.vtk"));
            write(&g, &p, enc).unwrap();
            let back = read(&p).unwrap();
            assert_eq!(back, g, "{enc:?}");
        }
        // Floats: the same to single precision, at half the size of doubles.
        let p = dir.path().join("w-float.vtk");
        write(&g, &p, Encoding::BinaryFloat).unwrap();
        let back = read(&p).unwrap();
        assert_eq!(back.dims, g.dims);
        for (a, b) in back.data.iter().zip(&g.data) {
            for c in 0..3 {
                assert!(
                    (a[c] - b[c]).abs() <= 1e-6 * b[c].abs().max(1.0),
                    "{a:?} {b:?}"
                );
            }
        }
        let doubles = std::fs::metadata(dir.path().join("w-Binary.vtk"))
            .unwrap()
            .len();
        let floats = std::fs::metadata(&p).unwrap().len();
        assert!(floats < doubles * 6 / 10, "{floats} vs {doubles}");
    }

    #[test]
    fn file_axes_are_enu() {
        let g = WindGrid::from_fn([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], [2, 3, 2], |_, _, _| {
            [0.5, -0.25, 0.0]
        });
        let text = String::from_utf8(to_bytes(&g, Encoding::Ascii)).unwrap();
        assert!(text.contains("DIMENSIONS 3 2 2"), "{text}");
        assert!(text.contains("ORIGIN 2.0 1.0 3.0"), "{text}");
        // East component first.
        assert!(text.contains("\n-0.25 0.5 0.0\n"), "{text}");
    }

    #[test]
    fn reads_float_binary_written_elsewhere() {
        let mut b = b"# vtk DataFile Version 2.0\nfrom a CFD tool\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 2 2 2\nASPECT_RATIO 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 8\nVECTORS U float\n".to_vec();
        for k in 0..8 {
            for c in [1.0f32, 2.0, k as f32] {
                b.extend_from_slice(&c.to_be_bytes());
            }
        }
        let g = parse(&b, "cfd.vtk").unwrap();
        assert_eq!(g.dims, [2, 2, 2]);
        // East 1, north 2 → stored (north, east, up) = (2, 1, k).
        assert_eq!(g.data[7], [2.0, 1.0, 7.0]);
    }

    /// Found reading the parser for the fuzz work (kept in fuzz/regressions/vtk/): DIMENSIONS
    /// whose product overflows a usize panicked (`attempt to multiply with overflow`), and a
    /// matching POINT_DATA reserved 3 doubles a point before any data was read (an abort on
    /// allocation failure from a 200-byte file).
    #[test]
    fn fuzz_huge_dimensions_neither_overflow_nor_allocate() {
        let head = |dims: &str, n: &str| {
            format!("# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS {dims}\nORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA {n}\nVECTORS wind double\n0 0 0\n")
        };
        let e = parse(head("10000000 10000000 10000000", "8").as_bytes(), "f.vtk").unwrap_err();
        assert!(e.to_string().contains("too many points"), "{e}");
        // 1e14 points claimed, one given: an error naming the count, not a 2.4 PB reservation.
        let e = parse(
            head("10000000 10000000 2", "200000000000000").as_bytes(),
            "f.vtk",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("expected 600000000000000 vector components, found 3"),
            "{e}"
        );
    }

    #[test]
    fn bad_files_say_where_and_what() {
        let good = String::from_utf8(to_bytes(&grid(), Encoding::Ascii)).unwrap();
        let cases = [
            (
                good.replace("# vtk", "# vtx"),
                "line 1",
                "# vtk DataFile Version",
            ),
            (good.replace("ASCII", "TEXT"), "line 3", "ASCII or BINARY"),
            (
                good.replace("STRUCTURED_POINTS", "RECTILINEAR_GRID"),
                "line 4",
                "STRUCTURED_POINTS",
            ),
            (
                good.replace("POINT_DATA 1323", "POINT_DATA 1000"),
                "line 8",
                "does not match",
            ),
            (
                good.replace("SPACING 12.5", "SPACING -12.5"),
                "line 7",
                "positive",
            ),
            (
                good.replace("VECTORS wind double", "SCALARS wind double"),
                "line 9",
                "VECTORS",
            ),
            (
                good.replacen("\n0.", "\nabc ", 1),
                "line 10",
                "`abc` is not a finite number",
            ),
            (
                good[..good.len() - 200].to_string(),
                "line",
                "vector components",
            ),
        ];
        for (text, line, needle) in cases {
            let e = parse(text.as_bytes(), "w.vtk").unwrap_err().to_string();
            assert!(
                e.contains("w.vtk") && e.contains(line) && e.contains(needle),
                "{e}"
            );
        }
        let mut bin = to_bytes(&grid(), Encoding::Binary);
        bin.truncate(bin.len() - 100);
        let e = parse(&bin, "b.vtk").unwrap_err().to_string();
        assert!(e.contains("expected 31752 bytes"), "{e}");
        let e = read(Path::new("/nonexistent/w.vtk"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/w.vtk"), "{e}");
    }
}
