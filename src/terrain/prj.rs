//! PURE: the `.prj` beside an ESRI ASCII grid: a WKT 1 coordinate system (as GDAL and ESRI
//! write them) read just far enough to recognise the CRS we read ([`Crs`]): a `GEOGCS` on
//! the WGS 84 or NAD83 datum, or a `PROJCS` that is a UTM zone on one of them (a
//! `Transverse_Mercator` projection with UTM's parameters: latitude of origin 0, central
//! meridian 6·zone − 183°, scale factor 0.9996, false easting 500 000 m, false northing 0 or
//! 10 000 000 m, in metres). Anything else is an error saying what was read.

use super::crs::{Crs, Datum};

/// The longest `.prj` read (real ones are well under 1 KiB).
pub const MAX_LEN: usize = 64 * 1024;
/// The deepest nesting of brackets read.
const MAX_DEPTH: usize = 16;

/// One WKT value: a quoted string, a number, a bare word (`EAST`) or a keyword with
/// bracketed arguments.
#[derive(Debug, Clone, PartialEq)]
enum Value {
    Text(String),
    Number(f64),
    Word(String),
    Node(Node),
}

#[derive(Debug, Clone, PartialEq)]
struct Node {
    keyword: String,
    args: Vec<Value>,
}

impl Node {
    /// The first argument, when it is a quoted name.
    fn name(&self) -> &str {
        match self.args.first() {
            Some(Value::Text(t)) => t,
            _ => "",
        }
    }

    /// The direct children with this keyword (case-insensitive).
    fn children<'a>(&'a self, keyword: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.args.iter().filter_map(move |a| match a {
            Value::Node(n) if n.keyword.eq_ignore_ascii_case(keyword) => Some(n),
            _ => None,
        })
    }

    fn child<'a>(&'a self, keyword: &'a str) -> Option<&'a Node> {
        self.children(keyword).next()
    }

    /// The number argument `i` (0-based).
    fn number(&self, i: usize) -> Option<f64> {
        match self.args.get(i) {
            Some(Value::Number(v)) => Some(*v),
            _ => None,
        }
    }
}

struct Parser<'a> {
    text: &'a [u8],
    at: usize,
}

impl Parser<'_> {
    fn skip_space(&mut self) {
        while self.at < self.text.len() && self.text[self.at].is_ascii_whitespace() {
            self.at += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_space();
        self.text.get(self.at).copied()
    }

    fn err(&self, what: &str) -> String {
        format!("WKT at byte {}: {what}", self.at + 1)
    }

    fn word(&mut self) -> String {
        let start = self.at;
        while self.at < self.text.len()
            && (self.text[self.at].is_ascii_alphanumeric()
                || matches!(self.text[self.at], b'_' | b'.' | b'-' | b'+'))
        {
            self.at += 1;
        }
        String::from_utf8_lossy(&self.text[start..self.at]).into_owned()
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        match self.peek() {
            Some(b'"') => {
                self.at += 1;
                let mut s = Vec::new();
                loop {
                    match self.text.get(self.at) {
                        None => return Err(self.err("a quoted string is not closed")),
                        Some(b'"') if self.text.get(self.at + 1) == Some(&b'"') => {
                            s.push(b'"');
                            self.at += 2;
                        }
                        Some(b'"') => {
                            self.at += 1;
                            break;
                        }
                        Some(&c) => {
                            s.push(c);
                            self.at += 1;
                        }
                    }
                }
                Ok(Value::Text(String::from_utf8_lossy(&s).into_owned()))
            }
            Some(c) if c.is_ascii_alphanumeric() || matches!(c, b'-' | b'+' | b'.' | b'_') => {
                let w = self.word();
                if let Ok(v) = w.parse::<f64>() {
                    return Ok(Value::Number(v));
                }
                if matches!(self.peek(), Some(b'[' | b'(')) {
                    Ok(Value::Node(self.node_after(w, depth)?))
                } else {
                    Ok(Value::Word(w))
                }
            }
            Some(c) => Err(self.err(&format!("unexpected `{}`", c as char))),
            None => Err(self.err("the text ends where a value was expected")),
        }
    }

    /// The bracketed arguments of `keyword`, the opening bracket next.
    fn node_after(&mut self, keyword: String, depth: usize) -> Result<Node, String> {
        if depth >= MAX_DEPTH {
            return Err(self.err(&format!("nested more than {MAX_DEPTH} deep")));
        }
        let close = match self.peek() {
            Some(b'[') => b']',
            Some(b'(') => b')',
            _ => return Err(self.err(&format!("`{keyword}` has no `[`"))),
        };
        self.at += 1;
        let mut args = Vec::new();
        if self.peek() == Some(close) {
            self.at += 1;
            return Ok(Node { keyword, args });
        }
        loop {
            args.push(self.value(depth + 1)?);
            match self.peek() {
                Some(b',') => self.at += 1,
                Some(c) if c == close => {
                    self.at += 1;
                    return Ok(Node { keyword, args });
                }
                _ => {
                    return Err(self.err(&format!(
                        "expected `,` or `{}` in `{keyword}`",
                        close as char
                    )))
                }
            }
        }
    }
}

/// Parses WKT text into its top node.
fn parse_wkt(text: &str) -> Result<Node, String> {
    if text.len() > MAX_LEN {
        return Err(format!("{} bytes, expected at most {MAX_LEN}", text.len()));
    }
    let mut p = Parser {
        text: text.trim_start_matches('\u{feff}').as_bytes(),
        at: 0,
    };
    let node = match p.value(0)? {
        Value::Node(n) => n,
        _ => {
            return Err(
                "not WKT: expected a coordinate system such as GEOGCS[...] or PROJCS[...]"
                    .to_string(),
            )
        }
    };
    if p.peek().is_some() {
        return Err(p.err("unexpected text after the coordinate system"));
    }
    Ok(node)
}

/// The datum of a `GEOGCS` node, from its `DATUM` name (`D_WGS_1984`, `WGS_1984`,
/// `North_American_Datum_1983`, `D_North_American_1983`, `NAD83`, ...).
fn datum(geogcs: &Node) -> Result<Datum, String> {
    let d = geogcs
        .child("DATUM")
        .ok_or_else(|| format!("GEOGCS[\"{}\"] has no DATUM", geogcs.name()))?;
    let key: String = d
        .name()
        .chars()
        .filter(char::is_ascii_alphanumeric)
        .collect::<String>()
        .to_ascii_uppercase();
    if key.contains("WGS1984") || key.contains("WGS84") {
        Ok(Datum::Wgs84)
    } else if key.contains("NAD1983")
        || key.contains("NAD83")
        || key.contains("NORTHAMERICAN1983")
        || key.contains("NORTHAMERICANDATUM1983")
    {
        Ok(Datum::Nad83)
    } else {
        Err(format!("DATUM[\"{}\"], expected WGS 84 or NAD83", d.name()))
    }
}

/// A `GEOGCS` in degrees on the Greenwich meridian.
fn geographic(geogcs: &Node) -> Result<Datum, String> {
    let datum = datum(geogcs)?;
    if let Some(pm) = geogcs.child("PRIMEM") {
        if pm.number(1).is_some_and(|v| v != 0.0) {
            return Err(format!(
                "PRIMEM[\"{}\", {}], expected Greenwich (0)",
                pm.name(),
                pm.number(1).unwrap_or(f64::NAN)
            ));
        }
    }
    if let Some(u) = geogcs.child("UNIT") {
        let deg = std::f64::consts::PI / 180.0;
        if !u.number(1).is_some_and(|v| (v - deg).abs() < 1e-12) {
            return Err(format!(
                "angular UNIT[\"{}\"], expected degrees (0.0174532925199433)",
                u.name()
            ));
        }
    }
    Ok(datum)
}

/// The CRS of a `.prj`'s WKT, or what was read and why it is not one we read.
pub fn parse_prj(text: &str) -> Result<Crs, String> {
    let top = parse_wkt(text)?;
    let kw = top.keyword.to_ascii_uppercase();
    match kw.as_str() {
        "GEOGCS" => Ok(Crs::Geographic {
            datum: geographic(&top)?,
        }),
        "PROJCS" => {
            let name = top.name().to_string();
            let geogcs = top
                .child("GEOGCS")
                .ok_or_else(|| format!("PROJCS[\"{name}\"] has no GEOGCS"))?;
            let datum = geographic(geogcs)?;
            let projection = top.child("PROJECTION").map(|p| p.name()).unwrap_or("");
            if !projection.eq_ignore_ascii_case("Transverse_Mercator") {
                return Err(format!(
                    "PROJCS[\"{name}\"] with PROJECTION[\"{projection}\"], expected a UTM zone \
                     (Transverse_Mercator)"
                ));
            }
            let param = |p: &str| {
                top.children("PARAMETER")
                    .find(|n| n.name().eq_ignore_ascii_case(p))
                    .and_then(|n| n.number(1))
            };
            let get = |p: &str| {
                param(p).ok_or_else(|| format!("PROJCS[\"{name}\"] has no PARAMETER[\"{p}\"]"))
            };
            let lat0 = get("latitude_of_origin")?;
            let cm = get("central_meridian")?;
            let k = get("scale_factor")?;
            let fe = get("false_easting")?;
            let fn_ = get("false_northing")?;
            let zone = (cm + 183.0) / 6.0;
            let utm_zone = (zone.fract() == 0.0 && (1.0..=60.0).contains(&zone)).then_some(zone);
            let north = if fn_ == 0.0 {
                Some(true)
            } else if fn_ == 10_000_000.0 {
                Some(false)
            } else {
                None
            };
            let (Some(zone), Some(north), true, true, true) =
                (utm_zone, north, lat0 == 0.0, k == 0.9996, fe == 500_000.0)
            else {
                return Err(format!(
                    "PROJCS[\"{name}\"]: Transverse_Mercator with latitude_of_origin {lat0}, \
                     central_meridian {cm}, scale_factor {k}, false_easting {fe}, \
                     false_northing {fn_}; expected a UTM zone (0, 6 zone - 183, 0.9996, \
                     500000, 0 or 10000000)"
                ));
            };
            match top.child("UNIT") {
                Some(u) if u.number(1) == Some(1.0) => {}
                Some(u) => {
                    return Err(format!(
                        "PROJCS[\"{name}\"] in UNIT[\"{}\", {}], expected metres (1)",
                        u.name(),
                        u.number(1).unwrap_or(f64::NAN)
                    ))
                }
                None => return Err(format!("PROJCS[\"{name}\"] has no UNIT, expected metres")),
            }
            let code = match datum {
                Datum::Wgs84 => (if north { 32600 } else { 32700 }) + zone as u32,
                Datum::Nad83 if north => 26900 + zone as u32,
                Datum::Nad83 => 0,
            };
            Crs::from_epsg(code).ok_or_else(|| {
                format!(
                    "PROJCS[\"{name}\"]: UTM zone {zone}{} on NAD83, expected NAD83 zones 1N-23N \
                     (EPSG:26901-26923) or a WGS 84 zone",
                    if north { "N" } else { "S" }
                )
            })
        }
        "PROJCRS" | "GEOGCRS" | "GEODCRS" | "BOUNDCRS" | "COMPOUNDCRS" => Err(format!(
            "{kw}[\"{}\"] is WKT 2, expected WKT 1 (GEOGCS or PROJCS, as GDAL writes a .prj)",
            top.name()
        )),
        _ => Err(format!(
            "{}[\"{}\"], expected GEOGCS (WGS 84 or NAD83) or PROJCS (a UTM zone)",
            top.keyword,
            top.name()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What GDAL 3.10 (rasterio 1.4) writes beside an AAIGrid in EPSG:32617.
    const UTM17N: &str = r#"PROJCS["WGS_1984_UTM_Zone_17N",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-81.0],PARAMETER["Scale_Factor",0.9996],PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]"#;

    /// The OGC flavour (GDAL's `ExportToWkt`), with AUTHORITY nodes and AXIS words.
    const OGC_4326: &str = r#"GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AXIS["Latitude",NORTH],AXIS["Longitude",EAST],AUTHORITY["EPSG","4326"]]"#;

    #[test]
    fn recognises_utm_and_geographic_wkt() {
        assert_eq!(parse_prj(UTM17N).unwrap(), Crs::from_epsg(32617).unwrap());
        assert_eq!(parse_prj(OGC_4326).unwrap(), Crs::from_epsg(4326).unwrap());
        let south = UTM17N
            .replace("False_Northing\",0.0", "False_Northing\",10000000.0")
            .replace("-81.0", "147.0");
        assert_eq!(parse_prj(&south).unwrap(), Crs::from_epsg(32755).unwrap());
        let nad = "GEOGCS[\"GCS_North_American_1983\",DATUM[\"D_North_American_1983\",\
                   SPHEROID[\"GRS_1980\",6378137.0,298.257222101]],PRIMEM[\"Greenwich\",0.0],\
                   UNIT[\"Degree\",0.0174532925199433]]\n";
        assert_eq!(parse_prj(nad).unwrap(), Crs::from_epsg(4269).unwrap());
        let nad_utm = UTM17N.replace("D_WGS_1984", "D_North_American_1983");
        assert_eq!(parse_prj(&nad_utm).unwrap(), Crs::from_epsg(26917).unwrap());
    }

    #[test]
    fn other_systems_say_what_was_read() {
        let lcc = UTM17N.replace("Transverse_Mercator", "Lambert_Conformal_Conic");
        let e = parse_prj(&lcc).unwrap_err();
        assert!(e.contains("PROJECTION[\"Lambert_Conformal_Conic\"]"), "{e}");
        let tm = UTM17N.replace("0.9996", "0.9999");
        assert!(parse_prj(&tm).unwrap_err().contains("scale_factor 0.9999"));
        let feet = UTM17N.replace(
            "UNIT[\"Meter\",1.0]",
            "UNIT[\"Foot_US\",0.3048006096012192]",
        );
        assert!(parse_prj(&feet).unwrap_err().contains("Foot_US"));
        let ed50 = OGC_4326.replace("\"WGS_1984\"", "\"European_Datum_1950\"");
        assert!(parse_prj(&ed50)
            .unwrap_err()
            .contains("DATUM[\"European_Datum_1950\"]"));
        assert!(
            parse_prj("PROJCRS[\"WGS 84 / UTM zone 17N\",BASEGEOGCRS[\"x\"]]")
                .unwrap_err()
                .contains("WKT 2")
        );
        assert!(parse_prj("LOCAL_CS[\"site\"]")
            .unwrap_err()
            .contains("LOCAL_CS[\"site\"], expected GEOGCS"));
        assert!(
            parse_prj("Projection UTM\nZone 17\n")
                .unwrap_err()
                .contains("not WKT")
                || parse_prj("Projection UTM\nZone 17\n")
                    .unwrap_err()
                    .contains("WKT at byte")
        );
        assert!(parse_prj("GEOGCS[\"x\"")
            .unwrap_err()
            .contains("WKT at byte"));
        let deep = "A[".repeat(40);
        assert!(parse_prj(&deep).unwrap_err().contains("nested more than"));
        assert!(parse_prj("").is_err());
    }
}
