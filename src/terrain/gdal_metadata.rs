//! PURE: the band scale, offset and unit GDAL keeps in a GeoTIFF's `GDAL_METADATA` tag
//! (42112), an XML string such as
//!
//! ```text
//! <GDALMetadata>
//!   <Item name="OFFSET" sample="0" role="offset">5</Item>
//!   <Item name="SCALE" sample="0" role="scale">0.1</Item>
//! </GDALMetadata>
//! ```
//!
//! GDAL's height is `raw * scale + offset` (an int16 DEM with scale 0.1 holds decimetres; read
//! raw, 536.4 m would be 5364 m), its no-data value compared with the raw value. Only the
//! first band's items (`sample="0"`) with the roles `scale`, `offset` and `unittype` are read;
//! other items (statistics, descriptions, other domains) are skipped. A bad value is refused
//! naming the item.

use super::vertical::{FOOT, US_SURVEY_FOOT};

/// The first band's scale, offset and unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandScaling {
    pub scale: f64,
    pub offset: f64,
    /// Metres per unit when a `unittype` item names one.
    pub metres_per_unit: Option<f64>,
}

impl Default for BandScaling {
    fn default() -> Self {
        BandScaling {
            scale: 1.0,
            offset: 0.0,
            metres_per_unit: None,
        }
    }
}

/// The value of attribute `name` in the attribute text of an element.
fn attribute<'a>(attrs: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = attrs;
    while let Some(at) = rest.find(name) {
        let before_ok = at == 0 || rest.as_bytes()[at - 1].is_ascii_whitespace();
        let after = rest[at + name.len()..].trim_start();
        if before_ok {
            if let Some(v) = after.strip_prefix('=') {
                let v = v.trim_start();
                let quote = v.chars().next()?;
                if quote == '"' || quote == '\'' {
                    let v = &v[1..];
                    return v.find(quote).map(|end| &v[..end]);
                }
            }
        }
        rest = &rest[at + name.len()..];
    }
    None
}

/// XML's five predefined entities replaced.
fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// Metres per unit of a GDAL unit type (`SetUnitType`: `m`, `metre`, `ft`, `US survey foot`..).
fn unit_type(text: &str) -> Option<f64> {
    match text.trim().to_ascii_lowercase().as_str() {
        "m" | "metre" | "meter" | "metres" | "meters" => Some(1.0),
        "ft" | "foot" | "feet" | "international foot" => Some(FOOT),
        "us survey foot" | "us-ft" | "ftus" | "us_survey_foot" | "us survey feet" => {
            Some(US_SURVEY_FOOT)
        }
        _ => None,
    }
}

/// Reads the first band's scale, offset and unit from the text of `GDAL_METADATA`.
pub fn parse(xml: &str) -> Result<BandScaling, String> {
    let mut out = BandScaling::default();
    let mut seen: Vec<&str> = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find("<Item") {
        rest = &rest[start + "<Item".len()..];
        let close = rest
            .find('>')
            .ok_or_else(|| "GDAL_METADATA: an <Item> element is not closed".to_string())?;
        let attrs = &rest[..close];
        rest = &rest[close + 1..];
        if attrs.ends_with('/') {
            continue; // an empty item
        }
        let end = rest
            .find("</Item>")
            .ok_or_else(|| "GDAL_METADATA: an <Item> has no </Item>".to_string())?;
        let text = unescape(&rest[..end]);
        rest = &rest[end + "</Item>".len()..];
        if attribute(attrs, "sample") != Some("0") || attribute(attrs, "domain").is_some() {
            continue;
        }
        let Some(role) = attribute(attrs, "role") else {
            continue;
        };
        let role = match role {
            "scale" => "scale",
            "offset" => "offset",
            "unittype" => "unittype",
            _ => continue,
        };
        if seen.contains(&role) {
            return Err(format!(
                "GDAL_METADATA gives the first band's {role} twice, expected it once"
            ));
        }
        seen.push(role);
        let number = || -> Result<f64, String> {
            text.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    format!(
                        "GDAL_METADATA item role=\"{role}\" sample=\"0\" is `{}`, expected a \
                         finite number",
                        text.trim()
                    )
                })
        };
        match role {
            "scale" => {
                let v = number()?;
                if v == 0.0 {
                    return Err(
                        "GDAL_METADATA item role=\"scale\" sample=\"0\" is 0, expected a \
                         non-zero scale (height = raw * scale + offset)"
                            .to_string(),
                    );
                }
                out.scale = v;
            }
            "offset" => out.offset = number()?,
            _ => {
                if text.trim().is_empty() {
                    continue;
                }
                out.metres_per_unit = Some(unit_type(&text).ok_or_else(|| {
                    format!(
                        "GDAL_METADATA item role=\"unittype\" sample=\"0\" is `{}`, expected \
                         heights in m, ft or US survey foot",
                        text.trim()
                    )
                })?);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// As rasterio 1.4 (GDAL 3.10) writes `scales = (0.1,)`, `offsets = (5.0,)`.
    const GDAL: &str = "<GDALMetadata>\n  <Item name=\"OFFSET\" sample=\"0\" role=\"offset\">5</Item>\n  <Item name=\"SCALE\" sample=\"0\" role=\"scale\">0.10000000000000001</Item>\n</GDALMetadata>\n\0";

    #[test]
    fn reads_gdal_scale_and_offset_of_the_first_band() {
        let s = parse(GDAL).unwrap();
        assert_eq!((s.scale, s.offset, s.metres_per_unit), (0.1, 5.0, None));
        assert_eq!(parse("").unwrap(), BandScaling::default());
        // Other bands, other domains and other roles are skipped.
        let other = "<GDALMetadata><Item name=\"SCALE\" sample=\"1\" role=\"scale\">7</Item>\
            <Item name=\"STATISTICS_MEAN\" sample=\"0\">x</Item>\
            <Item name=\"SCALE\" domain=\"X\" sample=\"0\" role=\"scale\">7</Item>\
            <Item name=\"UNITTYPE\" sample=\"0\" role=\"unittype\">ft</Item></GDALMetadata>";
        let s = parse(other).unwrap();
        assert_eq!(
            (s.scale, s.offset, s.metres_per_unit),
            (1.0, 0.0, Some(FOOT))
        );
    }

    #[test]
    fn bad_values_are_refused_by_name() {
        let e = parse(&GDAL.replace(">5<", ">five<")).unwrap_err();
        assert!(
            e.contains("role=\"offset\" sample=\"0\" is `five`, expected a finite number"),
            "{e}"
        );
        let e = parse(&GDAL.replace(">0.10000000000000001<", ">0<")).unwrap_err();
        assert!(e.contains("expected a non-zero scale"), "{e}");
        let e = parse(&GDAL.replace(">0.10000000000000001<", ">inf<")).unwrap_err();
        assert!(e.contains("role=\"scale\" sample=\"0\" is `inf`"), "{e}");
        let e = parse(&GDAL.replace("</Item>\n</GDAL", "\n</GDAL")).unwrap_err();
        assert!(e.contains("no </Item>"), "{e}");
        let e = parse(&GDAL.replace("role=\"offset\"", "role=\"scale\"")).unwrap_err();
        assert!(e.contains("scale twice"), "{e}");
        let e = parse("<Item sample=\"0\" role=\"unittype\">furlong</Item>").unwrap_err();
        assert!(e.contains("is `furlong`, expected heights in m"), "{e}");
    }
}
