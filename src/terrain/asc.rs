//! ESRI ASCII grids (`.asc`, as WindNinja and GDAL write them): the text parsed into a
//! [`MapGrid`] in its own map coordinates, and read as a local [`Raster`] (the frames are in
//! [`super::raster`]'s module doc).

use super::map_grid::MapGrid;
use super::raster::{Raster, MAX_CELLS};
use super::raster_error::RasterError;
use std::path::Path;

impl Raster {
    /// Reads an ESRI ASCII grid file; `origin = [origin_north, origin_east]` places the local
    /// origin in map coordinates (module doc).
    pub fn read_asc(path: &Path, origin: [f64; 2]) -> Result<Self, RasterError> {
        let text = super::bounded::read_text(path, super::bounded::MAX_RASTER_BYTES)?;
        Self::parse_asc(&text, path, origin)
    }

    /// Parses the text of an ESRI ASCII grid; `path` only names the file in errors.
    ///
    /// Header keys (case-insensitive, any order, one per line): `ncols`, `nrows`,
    /// `xllcorner` or `xllcenter`, `yllcorner` or `yllcenter`, `cellsize`, optional
    /// `NODATA_value`. Then `nrows` rows of `ncols` heights, north first (line breaks
    /// inside the data are not significant). A NODATA or non-finite height is an error.
    pub fn parse_asc(text: &str, path: &Path, origin: [f64; 2]) -> Result<Self, RasterError> {
        let grid = parse_asc_grid(text, path, false)?;
        let cell = grid.dx;
        grid.into_local(origin).ok_or_else(|| RasterError::Format {
            path: path.to_path_buf(),
            message: format!("cell size {cell} is not a usable cell size"),
        })
    }
}

/// The text of an ESRI ASCII grid as a [`MapGrid`] in its own map coordinates; `path` only
/// names the file in errors.
///
/// Header keys (case-insensitive, any order, one per line): `ncols`, `nrows`,
/// `xllcorner` or `xllcenter`, `yllcorner` or `yllcenter`, `cellsize`, optional
/// `NODATA_value`. Then `nrows` rows of `ncols` heights, north first (line breaks inside the
/// data are not significant). A NODATA or non-finite height is an error naming its line, row
/// and column, unless `allow_nodata` (a georeferenced grid, whose missing values only matter
/// where the mission needs them: [`super::resample`]), when it is kept as NaN.
pub fn parse_asc_grid(text: &str, path: &Path, allow_nodata: bool) -> Result<MapGrid, RasterError> {
    let header_err = |line: usize, message: String| RasterError::Header {
        path: path.to_path_buf(),
        line,
        message,
    };
    let mut ncols = None;
    let mut nrows = None;
    let mut xll: Option<(f64, bool)> = None; // (value, is_centre)
    let mut yll: Option<(f64, bool)> = None;
    let mut cellsize = None;
    let mut nodata: Option<(f64, String)> = None;

    let mut lines = text.lines().enumerate().peekable();
    while let Some(&(i, line)) = lines.peek() {
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else {
            lines.next();
            continue; // blank line in the header
        };
        let complete = ncols.is_some()
            && nrows.is_some()
            && xll.is_some()
            && yll.is_some()
            && cellsize.is_some();
        let known = matches!(
            key.to_ascii_lowercase().as_str(),
            "ncols"
                | "nrows"
                | "xllcorner"
                | "xllcenter"
                | "yllcorner"
                | "yllcenter"
                | "cellsize"
                | "nodata_value"
                | "dx"
                | "dy"
        );
        // The first data line: a number (`nan` included), or, once the header is
        // complete, an unknown word on a line of `ncols` words (so a bad value is
        // reported as a bad value, and a stray header key as a header key).
        let row_like = ncols == Some(line.split_whitespace().count());
        if key.parse::<f64>().is_ok() || (complete && !known && row_like) {
            break;
        }
        lines.next();
        let line_no = i + 1;
        let value = words
            .next()
            .ok_or_else(|| header_err(line_no, format!("header key `{key}` has no value")))?;
        if let Some(extra) = words.next() {
            return Err(header_err(
                line_no,
                format!("header key `{key}`: unexpected `{extra}` after the value"),
            ));
        }
        let number = |what: &str| -> Result<f64, RasterError> {
            value
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    header_err(line_no, format!("`{key}` is `{value}`, expected {what}"))
                })
        };
        let count = || -> Result<usize, RasterError> {
            value
                .parse::<usize>()
                .ok()
                .filter(|n| *n >= 2)
                .ok_or_else(|| {
                    header_err(
                        line_no,
                        format!("`{key}` is `{value}`, expected a whole number >= 2"),
                    )
                })
        };
        let once = |seen: bool| -> Result<(), RasterError> {
            if seen {
                Err(header_err(
                    line_no,
                    format!("header key `{key}` given twice"),
                ))
            } else {
                Ok(())
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => {
                once(ncols.is_some())?;
                ncols = Some(count()?);
            }
            "nrows" => {
                once(nrows.is_some())?;
                nrows = Some(count()?);
            }
            k @ ("xllcorner" | "xllcenter") => {
                once(xll.is_some())?;
                xll = Some((number("an easting in metres")?, k == "xllcenter"));
            }
            k @ ("yllcorner" | "yllcenter") => {
                once(yll.is_some())?;
                yll = Some((number("a northing in metres")?, k == "yllcenter"));
            }
            "cellsize" => {
                once(cellsize.is_some())?;
                let c = number("a cell size > 0 in metres")?;
                if c <= 0.0 {
                    return Err(header_err(
                        line_no,
                        format!("`cellsize` is `{value}`, expected a cell size > 0 in metres"),
                    ));
                }
                cellsize = Some(c);
            }
            "nodata_value" => {
                once(nodata.is_some())?;
                let v = value.parse::<f64>().map_err(|_| {
                    header_err(line_no, format!("`{key}` is `{value}`, expected a number"))
                })?;
                nodata = Some((v, value.to_string()));
            }
            "dx" | "dy" => {
                return Err(header_err(
                    line_no,
                    format!("`{key}`: non-square cells are not supported, expected `cellsize`"),
                ))
            }
            _ => {
                return Err(header_err(
                    line_no,
                    format!(
                        "unknown header key `{key}`, expected ncols, nrows, xllcorner, \
                         xllcenter, yllcorner, yllcenter, cellsize or NODATA_value"
                    ),
                ))
            }
        }
    }
    let missing = |key: &'static str, expected: &'static str| RasterError::MissingKey {
        path: path.to_path_buf(),
        key,
        expected,
    };
    let cols = ncols.ok_or_else(|| missing("ncols", "number of columns"))?;
    let rows = nrows.ok_or_else(|| missing("nrows", "number of rows"))?;
    let (xll, x_centre) =
        xll.ok_or_else(|| missing("xllcorner", "xllcorner or xllcenter, an easting"))?;
    let (yll, y_centre) =
        yll.ok_or_else(|| missing("yllcorner", "yllcorner or yllcenter, a northing"))?;
    let cell = cellsize.ok_or_else(|| missing("cellsize", "cell size in metres"))?;

    let expected = rows
        .checked_mul(cols)
        .filter(|n| *n <= MAX_CELLS)
        .ok_or_else(|| RasterError::Header {
            path: path.to_path_buf(),
            line: 1,
            message: format!("{cols} x {rows} cells, expected at most {MAX_CELLS} cells in all"),
        })?;
    // Filled as values are read: the header alone must not allocate for 2^28 cells the
    // file does not hold (a value takes at least 2 bytes of text).
    let mut north_first = Vec::with_capacity(expected.min(text.len() / 2 + 1));
    let mut found = 0usize;
    for (i, line) in lines {
        for word in line.split_whitespace() {
            if found >= expected {
                // Count every value so the message says how many there are.
                found += 1;
                continue;
            }
            let file_row = found / cols; // 0 = north
            let col = found % cols;
            let v = word.parse::<f64>().map_err(|_| RasterError::Value {
                path: path.to_path_buf(),
                line: i + 1,
                row: file_row + 1,
                col: col + 1,
                text: word.to_string(),
            })?;
            let is_nodata = nodata.as_ref().is_some_and(|(nd, _)| v == *nd);
            if (is_nodata || !v.is_finite()) && allow_nodata {
                north_first.push(f64::NAN);
                found += 1;
                continue;
            }
            if is_nodata || !v.is_finite() {
                return Err(RasterError::NoData {
                    path: path.to_path_buf(),
                    line: i + 1,
                    row: file_row + 1,
                    col: col + 1,
                    text: if is_nodata {
                        format!("NODATA_value {}", nodata.as_ref().map_or("", |n| &n.1))
                    } else {
                        format!("`{word}`")
                    },
                });
            }
            north_first.push(v);
            found += 1;
        }
    }
    if found != expected {
        return Err(RasterError::Count {
            path: path.to_path_buf(),
            expected,
            found,
        });
    }
    // Rows south first, as the raster holds them.
    let z = north_first
        .chunks_exact(cols)
        .rev()
        .flatten()
        .copied()
        .collect();
    // Centre of the south-west cell in map coordinates.
    let east0 = if x_centre { xll } else { xll + cell / 2.0 };
    let north0 = if y_centre { yll } else { yll + cell / 2.0 };
    Ok(MapGrid {
        rows,
        cols,
        dx: cell,
        dy: cell,
        x0: east0,
        y0: north0,
        z,
        file: super::map_grid::FileIndex::north_up(rows),
    })
}
