//! The mesh points of OpenFOAM (`constant/polyMesh/points`, ASCII) and the move that makes
//! blockMesh's unit-height box follow the terrain.

use super::CfdError;
use leeway::terrain::HeightMap;

/// A parsed `points` file: the text before the count (the FoamFile header, kept verbatim) and
/// the points `(x east, y north, z up)`.
#[derive(Debug, Clone, PartialEq)]
pub struct PointsFile {
    pub header: String,
    pub points: Vec<[f64; 3]>,
}

/// Parse an ASCII `points` file; `name` is used in messages.
pub fn parse(text: &str, name: &str) -> Result<PointsFile, CfdError> {
    let err = |line: usize, message: String| CfdError::Parse {
        path: name.to_string(),
        line,
        message,
    };
    let lines: Vec<&str> = text.lines().collect();
    // The count is the first line after the header's closing brace that is a bare integer.
    let close = lines
        .iter()
        .position(|l| l.trim() == "}")
        .ok_or_else(|| err(1, "expected a FoamFile header ending with `}`".into()))?;
    let (count_at, count) = lines
        .iter()
        .enumerate()
        .skip(close + 1)
        .find_map(|(i, l)| l.trim().parse::<usize>().ok().map(|n| (i, n)))
        .ok_or_else(|| {
            err(
                close + 2,
                "expected the number of points after the header (is the mesh written in binary? set writeFormat ascii)".into(),
            )
        })?;
    if lines.get(count_at + 1).map(|l| l.trim()) != Some("(") {
        return Err(err(
            count_at + 2,
            "expected `(` after the number of points".into(),
        ));
    }
    let mut points = Vec::with_capacity(count);
    for k in 0..count {
        let at = count_at + 2 + k;
        let l = lines.get(at).ok_or_else(|| {
            err(
                at + 1,
                format!("expected {count} points, the file ends after {k}"),
            )
        })?;
        let inner = l
            .trim()
            .strip_prefix('(')
            .and_then(|s| s.strip_suffix(')'))
            .ok_or_else(|| err(at + 1, format!("expected `(x y z)`, found `{}`", l.trim())))?;
        let mut p = [0.0; 3];
        let words: Vec<&str> = inner.split_whitespace().collect();
        if words.len() != 3 {
            return Err(err(
                at + 1,
                format!("expected three numbers, found `{inner}`"),
            ));
        }
        for (c, w) in words.iter().enumerate() {
            p[c] = w
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(at + 1, format!("`{w}` is not a finite number")))?;
        }
        points.push(p);
    }
    if lines.get(count_at + 2 + count).map(|l| l.trim()) != Some(")") {
        return Err(err(
            count_at + 3 + count,
            format!("expected `)` after {count} points"),
        ));
    }
    Ok(PointsFile {
        header: lines[..count_at].join("\n"),
        points,
    })
}

/// The file's text again (header, count, points at full precision).
pub fn format(file: &PointsFile) -> String {
    let mut s = String::with_capacity(file.header.len() + file.points.len() * 48);
    s.push_str(&file.header);
    s.push('\n');
    s.push_str(&format!("{}\n(\n", file.points.len()));
    for p in &file.points {
        s.push_str(&format!("({} {} {})\n", p[0], p[1], p[2]));
    }
    s.push_str(")\n");
    s
}

/// Move the points of a box with `z` in `[0, 1]` (ENU) so that `z = 0` lies on the terrain
/// and `z = 1` at the flat `top`: `z' = g + z (top − g)`, `g` the ground under the point. The
/// layers keep their relative thickness (the blockMesh grading) in every column.
pub fn follow_terrain(points: &mut [[f64; 3]], terrain: &dyn HeightMap, top: f64) {
    for p in points {
        // ENU: x east is the mission's y, y north its x.
        let g = terrain.height(p[1], p[0]);
        p[2] = g + p[2] * (top - g);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = "FoamFile\n{\n    version 2.0;\n    object points;\n}\n// * * //\n\n\n3\n(\n(0 0 0)\n(1 2 0.5)\n(-3.5 4 1)\n)\n\n\n// *** //\n";

    #[test]
    fn parse_format_round_trip() {
        let f = parse(SAMPLE, "points").unwrap();
        assert_eq!(
            f.points,
            vec![[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [-3.5, 4.0, 1.0]]
        );
        let again = parse(&format(&f), "points").unwrap();
        assert_eq!(again, f);
    }

    #[test]
    fn bad_files_name_the_line() {
        let e = parse(&SAMPLE.replace("(1 2 0.5)", "(1 x 0.5)"), "pts")
            .unwrap_err()
            .to_string();
        assert!(e.contains("pts, line 12") && e.contains("`x`"), "{e}");
        let e = parse(&SAMPLE.replace("(-3.5 4 1)\n", ""), "pts")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("expected `(x y z)`") || e.contains("ends after"),
            "{e}"
        );
        assert!(parse("no header", "pts").is_err());
    }

    #[test]
    fn points_follow_the_terrain_and_keep_a_flat_top() {
        struct Slope;
        impl HeightMap for Slope {
            fn height(&self, x: f64, _y: f64) -> f64 {
                0.1 * x
            }
        }
        // ENU (east 5, north 20): ground 2 m.
        let mut p = vec![[5.0, 20.0, 0.0], [5.0, 20.0, 0.5], [5.0, 20.0, 1.0]];
        follow_terrain(&mut p, &Slope, 102.0);
        assert_eq!(p[0][2], 2.0);
        assert_eq!(p[1][2], 52.0);
        assert_eq!(p[2][2], 102.0);
    }
}
