//! `leeway policy info POLICY [--at x,y,heading[,rate]]...` and
//! `leeway policy export POLICY --csv [-o FILE]`.

use crate::policy::{self, PolicyError, Probe};
use std::io::Write;
use std::path::Path;
use thiserror::Error;

/// A bad `--at` point.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("bad point {text:?}: {reason} (expected x,y,heading_deg[,rate_deg_s], e.g. 95,5,180)")]
pub struct ProbeError {
    pub text: String,
    pub reason: String,
}

/// Parse `x,y,heading[,rate]` (metres, degrees, degrees per second; rate defaults to 0).
pub fn parse_probe(text: &str) -> Result<Probe, ProbeError> {
    let err = |reason: String| ProbeError {
        text: text.to_string(),
        reason,
    };
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if !(3..=4).contains(&parts.len()) {
        return Err(err(format!("found {} numbers", parts.len())));
    }
    let names = ["x", "y", "heading", "rate"];
    let mut v = [0.0; 4];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| err(format!("{} {p:?} is not a finite number", names[i])))?;
    }
    Ok(Probe {
        name: text.to_string(),
        x: v[0],
        y: v[1],
        heading_deg: v[2],
        rate_deg_s: v[3],
    })
}

/// The `policy info` text of a policy file.
pub fn info(path: &Path, probes: &[Probe]) -> Result<String, PolicyError> {
    let p = policy::load(path, None)?;
    Ok(policy::info(&p, probes))
}

/// Export a policy file as CSV to `output` (atomically) or to `stdout` (a closed pipe ends
/// the export quietly).
pub fn export_csv(
    path: &Path,
    output: Option<&Path>,
    stdout: &mut dyn Write,
) -> Result<(), PolicyError> {
    let p = policy::load(path, None)?;
    match output {
        Some(o) => policy::export_csv_file(&p, o),
        // A closed pipe (`leeway policy export p --csv | head`) is the reader's choice to
        // stop, not a failure.
        None => match policy::export_csv(&p, stdout) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
            r => r.map_err(|source| PolicyError::Io {
                action: "write the csv export of",
                path: path.to_path_buf(),
                source,
            }),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probes_parse_and_errors_name_the_number() {
        let p = parse_probe("95, 5,180").unwrap();
        assert_eq!(
            (p.x, p.y, p.heading_deg, p.rate_deg_s),
            (95.0, 5.0, 180.0, 0.0)
        );
        assert_eq!(parse_probe("1,2,3,-1.5").unwrap().rate_deg_s, -1.5);
        let e = parse_probe("1,2").unwrap_err();
        assert!(e.to_string().contains("found 2 numbers"), "{e}");
        let e = parse_probe("1,north,3").unwrap_err();
        assert!(
            e.to_string().contains("y \"north\" is not a finite number"),
            "{e}"
        );
        assert!(parse_probe("1,2,inf").is_err());
    }

    #[test]
    fn info_and_export_from_a_real_file() {
        let p = crate::policy::tests::small_policy();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.policy");
        crate::policy::write_atomic(&path, &p).unwrap();
        let text = info(&path, &[parse_probe("45,5,180").unwrap()]).unwrap();
        assert!(text.contains("start 45,5,180"), "{text}");
        let mut out = Vec::new();
        export_csv(&path, None, &mut out).unwrap();
        let out = String::from_utf8(out).unwrap();
        assert_eq!(out.lines().count(), 1 + p.values.len());
        let csv = dir.path().join("p.csv");
        export_csv(&path, Some(&csv), &mut Vec::new()).unwrap();
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), out);
        // A reader that hangs up is not an error; other write errors are.
        struct Hangup(std::io::ErrorKind);
        impl Write for Hangup {
            fn write(&mut self, _: &[u8]) -> std::io::Result<usize> {
                Err(self.0.into())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        export_csv(&path, None, &mut Hangup(std::io::ErrorKind::BrokenPipe)).unwrap();
        let e = export_csv(&path, None, &mut Hangup(std::io::ErrorKind::Other)).unwrap_err();
        assert!(
            e.to_string().starts_with("cannot write the csv export"),
            "{e}"
        );
        let e = info(&dir.path().join("nope"), &[]).unwrap_err();
        assert!(e.to_string().starts_with("cannot read policy file"), "{e}");
    }
}
