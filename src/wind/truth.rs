//! PURE: the truth (actual) wind the SITL flies in, as `leeway eval --truth`, `leeway demo` and
//! `leeway-sitl --wind` spell it, parsed once here for the evaluation and the SITL alike:
//! `uniform:SPEED[:TOWARDS_DEG[:UP_MPS]]` (UP_MPS the air's vertical velocity, up positive:
//! `-0.1` is a 0.1 m/s downdraft, default 0), `analytic:SPEED[:TOWARDS_DEG]`, `field:PATH`,
//! `field*SCALE:PATH` (the field's velocities times SCALE: the same flow pattern in a stronger or
//! weaker free stream, as a neutral boundary layer at these Reynolds numbers scales to first
//! order). Directions are where the air goes, degrees from north towards east (default 0, the
//! paper's +x). The SITL builds the wind models from it (`leeway_sitl::sim::LoadedWind`).

use std::path::{Path, PathBuf};
use std::str::FromStr;

/// A truth-wind spec that does not parse: the spec as given and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("wind spec `{spec}`: {message}")]
pub struct TruthWindError {
    pub spec: String,
    pub message: String,
}

/// A parsed truth-wind spec.
#[derive(Debug, Clone, PartialEq)]
pub enum TruthWind {
    Uniform {
        speed: f64,
        towards_deg: f64,
        /// Vertical air velocity, m/s, up positive (a downdraft is negative).
        up_mps: f64,
    },
    Analytic {
        speed: f64,
        towards_deg: f64,
    },
    Field {
        path: PathBuf,
    },
    /// A field file with every velocity multiplied by `scale`.
    ScaledField {
        path: PathBuf,
        scale: f64,
    },
}

impl TruthWind {
    /// The wind-field file a `field:` or `field*SCALE:` spec reads.
    pub fn field_path(&self) -> Option<&Path> {
        match self {
            TruthWind::Field { path } | TruthWind::ScaledField { path, .. } => Some(path),
            TruthWind::Uniform { .. } | TruthWind::Analytic { .. } => None,
        }
    }
}

/// The spec as [`FromStr`] reads it, the defaults left out (`uniform:0.4`, not
/// `uniform:0.4:0:0`): what the flight workers' job lines, the table and the SITL's `--wind`
/// carry, so that a spec written the usual way reads back as the same text.
impl std::fmt::Display for TruthWind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TruthWind::Uniform {
                speed,
                towards_deg,
                up_mps,
            } => {
                write!(f, "uniform:{speed}")?;
                if *towards_deg != 0.0 || *up_mps != 0.0 {
                    write!(f, ":{towards_deg}")?;
                }
                if *up_mps != 0.0 {
                    write!(f, ":{up_mps}")?;
                }
                Ok(())
            }
            TruthWind::Analytic { speed, towards_deg } => {
                write!(f, "analytic:{speed}")?;
                if *towards_deg != 0.0 {
                    write!(f, ":{towards_deg}")?;
                }
                Ok(())
            }
            TruthWind::Field { path } => write!(f, "field:{}", path.display()),
            TruthWind::ScaledField { path, scale } => {
                write!(f, "field*{scale}:{}", path.display())
            }
        }
    }
}

serde_by_name!(TruthWind);

impl FromStr for TruthWind {
    type Err = TruthWindError;

    /// The kind before the first `:`, then that kind's own grammar.
    fn from_str(s: &str) -> Result<TruthWind, TruthWindError> {
        let err = |message: String| TruthWindError {
            spec: s.to_string(),
            message,
        };
        let (kind, rest) = s.split_once(':').ok_or_else(|| {
            err("expected `uniform:SPEED[:TOWARDS_DEG[:UP_MPS]]`, `analytic:SPEED[:TOWARDS_DEG]`, `field:PATH` or `field*SCALE:PATH`".into())
        })?;
        match kind {
            "uniform" => uniform(rest).map_err(err),
            "analytic" => analytic(rest).map_err(err),
            "field" => {
                if rest.is_empty() {
                    return Err(err("`field:` needs a PATH to a VTK file".into()));
                }
                Ok(TruthWind::Field {
                    path: PathBuf::from(rest),
                })
            }
            scaled if scaled.starts_with("field*") => {
                scaled_field(&scaled["field*".len()..], rest).map_err(err)
            }
            other => Err(err(format!(
                "unknown wind kind `{other}`; expected `uniform`, `analytic`, `field` or `field*SCALE`"
            ))),
        }
    }
}

/// `SPEED[:TOWARDS_DEG[:UP_MPS]]` after `uniform:`.
fn uniform(rest: &str) -> Result<TruthWind, String> {
    let mut parts = rest.split(':');
    let (speed, towards_deg) = speed_and_towards(&mut parts)?;
    let up_mps = optional_number(
        parts.next(),
        "UP_MPS",
        |v| v.is_finite() && v.abs() <= 5.0,
        "must be a vertical air speed within ±5 m/s",
    )?;
    if let Some(extra) = parts.next() {
        return Err(format!("unexpected `:{extra}` after UP_MPS"));
    }
    Ok(TruthWind::Uniform {
        speed,
        towards_deg,
        up_mps,
    })
}

/// `SPEED[:TOWARDS_DEG]` after `analytic:`.
fn analytic(rest: &str) -> Result<TruthWind, String> {
    let mut parts = rest.split(':');
    let (speed, towards_deg) = speed_and_towards(&mut parts)?;
    if let Some(extra) = parts.next() {
        return Err(format!("unexpected `:{extra}` after TOWARDS_DEG"));
    }
    Ok(TruthWind::Analytic { speed, towards_deg })
}

/// The `SPEED[:TOWARDS_DEG]` both steady kinds begin with (the direction 0 when left out).
fn speed_and_towards<'a>(parts: &mut impl Iterator<Item = &'a str>) -> Result<(f64, f64), String> {
    let speed_s = parts.next().unwrap_or("");
    let speed: f64 = speed_s
        .parse()
        .map_err(|_| format!("SPEED `{speed_s}` is not a number"))?;
    if !(speed.is_finite() && speed >= 0.0) {
        return Err(format!("SPEED {speed} must be a non-negative number (m/s)"));
    }
    let towards_deg = optional_number(
        parts.next(),
        "TOWARDS_DEG",
        f64::is_finite,
        "must be finite",
    )?;
    Ok((speed, towards_deg))
}

/// An optional `:NUMBER` part of a spec: 0 when left out, else the number if `ok` holds,
/// the error saying `{name} {value} {must}`.
fn optional_number(
    part: Option<&str>,
    name: &str,
    ok: impl Fn(f64) -> bool,
    must: &str,
) -> Result<f64, String> {
    let Some(text) = part else {
        return Ok(0.0);
    };
    let v: f64 = text
        .parse()
        .map_err(|_| format!("{name} `{text}` is not a number"))?;
    if !ok(v) {
        return Err(format!("{name} {v} {must}"));
    }
    Ok(v)
}

/// `field*SCALE:PATH`: `scale` the text between `*` and `:`, `path` the rest.
fn scaled_field(scale: &str, path: &str) -> Result<TruthWind, String> {
    let text = scale;
    let scale: f64 = text
        .parse()
        .map_err(|_| format!("SCALE `{text}` is not a number"))?;
    if !(scale.is_finite() && scale >= 0.0) {
        return Err(format!("SCALE {scale} must be a non-negative number"));
    }
    if path.is_empty() {
        return Err("`field*SCALE:` needs a PATH to a VTK file".into());
    }
    Ok(TruthWind::ScaledField {
        path: PathBuf::from(path),
        scale,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_form() {
        assert_eq!(
            "uniform:0.4".parse::<TruthWind>().unwrap(),
            TruthWind::Uniform {
                speed: 0.4,
                towards_deg: 0.0,
                up_mps: 0.0
            }
        );
        assert_eq!(
            "uniform:0.6:0:-0.1".parse::<TruthWind>().unwrap(),
            TruthWind::Uniform {
                speed: 0.6,
                towards_deg: 0.0,
                up_mps: -0.1
            }
        );
        assert_eq!(
            "analytic:0.4:90".parse::<TruthWind>().unwrap(),
            TruthWind::Analytic {
                speed: 0.4,
                towards_deg: 90.0
            }
        );
        assert_eq!(
            "field:/tmp/a:b.vtk".parse::<TruthWind>().unwrap(),
            TruthWind::Field {
                path: "/tmp/a:b.vtk".into()
            }
        );
    }

    #[test]
    fn a_field_may_be_scaled() {
        assert_eq!(
            "field*1.5:/tmp/a.vtk".parse::<TruthWind>().unwrap(),
            TruthWind::ScaledField {
                path: "/tmp/a.vtk".into(),
                scale: 1.5
            }
        );
        for (s, needle) in [
            ("field*x:/a.vtk", "SCALE `x`"),
            ("field*-1:/a.vtk", "non-negative"),
            ("field*2:", "needs a PATH"),
        ] {
            let e = s.parse::<TruthWind>().unwrap_err().to_string();
            assert!(e.contains(needle), "{s}: {e}");
        }
    }

    /// Written the usual way, a spec reads back as the same text; any spec reads back as the
    /// same wind; and it crosses a JSON line as that text.
    #[test]
    fn a_spec_is_written_as_it_is_read() {
        for text in [
            "uniform:0",
            "uniform:0.4",
            "uniform:0.4:90",
            "uniform:0.6:0:-0.1",
            "uniform:0.6:45:0.2",
            "analytic:0.4",
            "analytic:0.4:10",
            "field:mission/paper-hills-cfd.vtk",
            "field:/tmp/a:b.vtk",
            "field*1.5:mission/paper-hills-cfd.vtk",
        ] {
            let wind: TruthWind = text.parse().unwrap();
            assert_eq!(wind.to_string(), text);
            assert_eq!(serde_json::to_string(&wind).unwrap(), format!("\"{text}\""));
            assert_eq!(
                serde_json::from_str::<TruthWind>(&format!("\"{text}\"")).unwrap(),
                wind
            );
        }
        for (text, written) in [
            ("uniform:0.40:0", "uniform:0.4"),
            ("uniform:0.4:0:0", "uniform:0.4"),
            ("analytic:1e-1:0", "analytic:0.1"),
        ] {
            let wind: TruthWind = text.parse().unwrap();
            assert_eq!(wind.to_string(), written);
            assert_eq!(written.parse::<TruthWind>().unwrap(), wind);
        }
        let e = serde_json::from_str::<TruthWind>("\"storm:3\"").unwrap_err();
        assert!(e.to_string().contains("unknown wind kind `storm`"), "{e}");
    }

    #[test]
    fn errors_say_what_was_expected() {
        for (s, needle) in [
            ("uniform", "expected `uniform:SPEED"),
            ("uniform:fast", "SPEED `fast` is not a number"),
            ("uniform:-1", "non-negative"),
            ("analytic:0.4:north", "TOWARDS_DEG `north`"),
            ("analytic:0.4:0:1", "unexpected `:1`"),
            ("uniform:0.4:0:down", "UP_MPS `down` is not a number"),
            ("uniform:0.4:0:-9", "within ±5 m/s"),
            ("uniform:0.4:0:0:1", "unexpected `:1` after UP_MPS"),
            ("field:", "needs a PATH"),
            ("storm:3", "unknown wind kind `storm`"),
        ] {
            let e = s.parse::<TruthWind>().unwrap_err().to_string();
            assert!(e.contains(needle), "{s}: {e}");
            assert!(e.contains(s), "{s}: {e}");
        }
    }
}
