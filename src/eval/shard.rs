//! Splitting an evaluation's matrix into shards, and the checks that let `leeway eval merge`
//! join shards flown anywhere (a Slurm array, a Kubernetes indexed job, Ray tasks) into the
//! table one machine would have written. Pure: cases, manifests and command lines in,
//! selections and errors out; the shard directory's files are [`super::shard_dir`]'s.
//!
//! Shard `K/N` (0-based `K`, so that `$SLURM_ARRAY_TASK_ID` with `--array=0-(N-1)` and
//! Kubernetes' `$JOB_COMPLETION_INDEX` are shard numbers as they are) flies the cases whose id
//! is `K` modulo `N`. A case is one (row, seed), so a shard is a set of rows and seeds, and as
//! the cases are seed-major, every shard holds every row's first seeds: shards take equally
//! long, whatever the rows cost.
//!
//! A shard is known by its manifest ([`Manifest`]): the command that made it, with its own
//! `--shard` and `-o` taken out ([`CommandLine::normalized`]), and a fingerprint of what the
//! flights depend on (the mission and wind files, the policies, the two binaries). Shards
//! merge only when both agree, every shard `0..N` is there exactly once, and each holds its
//! own flights and no other.

use super::matrix::Case;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a shard directory's manifest says it is: this format.
pub const FORMAT: &str = "leeway-eval-shard/1";

/// Shard `index` of `count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `K/N` with `0 <= K < N`.
    fn from_str(text: &str) -> Result<Shard, String> {
        let bad = |why: &str| format!("`{text}`: {why}");
        let (k, n) = text
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, shard K (from 0) of N"))?;
        let index: u64 = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let count: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        if count == 0 {
            return Err(bad("N must be at least 1"));
        }
        if index >= count {
            return Err(bad("K counts from 0 and must be below N"));
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether the case with this id is this shard's.
    pub fn owns(&self, case_id: u64) -> bool {
        case_id % self.count == self.index
    }

    /// This shard's cases, in matrix order.
    pub fn select(&self, cases: &[Case]) -> Vec<Case> {
        cases.iter().filter(|c| self.owns(c.id)).copied().collect()
    }
}

/// How the output directory was named on a command line, so that a merge can name its own in
/// the same place and the same way.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutputArg {
    /// Where in [`CommandLine::args`] the output argument stood.
    pub at: usize,
    /// `-o` or `--output` followed by the directory as the next argument, or `--output=` /
    /// `-o` glued to it (`joined`).
    pub flag: String,
    pub joined: bool,
}

/// A `leeway eval` command line: the words before the evaluation's own arguments (the binary,
/// `eval`) and those arguments.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct CommandLine {
    pub prefix: Vec<String>,
    pub args: Vec<String>,
}

/// A command line without its `--shard` and its output directory: what every shard of one
/// campaign, and the one-machine run of it, have in common.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Normalized {
    pub prefix: Vec<String>,
    pub args: Vec<String>,
    pub output: Option<OutputArg>,
}

impl CommandLine {
    /// Split a process's argument vector after its first `eval` (the subcommand).
    pub fn from_argv(argv: &[String]) -> CommandLine {
        let split = argv
            .iter()
            .position(|a| a == "eval")
            .map_or(argv.len().min(1), |i| i + 1);
        CommandLine {
            prefix: argv[..split].to_vec(),
            args: argv[split..].to_vec(),
        }
    }

    /// The whole line, each word quoted for a POSIX shell where it needs it: what `command.txt`
    /// and `table.md` hold.
    pub fn shell(&self) -> String {
        self.prefix
            .iter()
            .chain(&self.args)
            .map(|a| quote(a))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The line without `--shard K/N` (or `--shard=K/N`) and without the output directory
    /// (`-o DIR`, `--output DIR`, `--output=DIR`, `-oDIR`), remembering where that stood.
    pub fn normalized(&self) -> Normalized {
        let mut args = Vec::new();
        let mut output = None;
        let mut words = self.args.iter();
        while let Some(a) = words.next() {
            if a == "--shard" {
                words.next();
            } else if a.starts_with("--shard=") {
            } else if a == "-o" || a == "--output" {
                words.next();
                output = Some(OutputArg {
                    at: args.len(),
                    flag: a.clone(),
                    joined: false,
                });
            } else if let Some(flag) = ["--output=", "-o"].iter().find(|f| a.starts_with(**f)) {
                output = Some(OutputArg {
                    at: args.len(),
                    flag: (*flag).to_string(),
                    joined: true,
                });
            } else {
                args.push(a.clone());
            }
        }
        Normalized {
            prefix: self.prefix.clone(),
            args,
            output,
        }
    }
}

impl Normalized {
    /// The command line with `out` as its output directory (in the place and form the
    /// original named its own; at the end as `-o OUT` if it named none).
    pub fn with_output(&self, out: &str) -> CommandLine {
        let mut args = self.args.clone();
        match &self.output {
            Some(o) if o.joined => args.insert(o.at.min(args.len()), format!("{}{out}", o.flag)),
            Some(o) => {
                let at = o.at.min(args.len());
                args.insert(at, out.to_string());
                args.insert(at, o.flag.clone());
            }
            None => args.extend(["-o".to_string(), out.to_string()]),
        }
        CommandLine {
            prefix: self.prefix.clone(),
            args,
        }
    }
}

/// A word as a POSIX shell reads it: bare when safe, else in single quotes.
fn quote(a: &str) -> String {
    if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"$`\\".contains(c)) {
        format!("'{}'", a.replace('\'', "'\\''"))
    } else {
        a.to_string()
    }
}

/// A shard directory's `shard.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: String,
    pub shard: Shard,
    /// The command, without `--shard` and the output directory.
    pub command: Normalized,
    /// What the flights depend on: a name (`mission`, `leeway-sitl`, `policy terrain_0.4_0`,
    /// ...) and its `sha256:` digest.
    pub fingerprint: BTreeMap<String, String>,
    /// The ids of the flights in `flights.jsonl`, in order.
    pub flights: Vec<u64>,
    /// Wall time of the shard's flying, s, and its worker processes (for `timing.txt`).
    pub fly_wall_s: f64,
    pub workers: usize,
}

/// Why shards cannot be merged. Each names the shard directories and the field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    #[error("no shard directories given")]
    None,
    #[error("{dir}: shard.json field `format` is `{got}`, expected `{FORMAT}`")]
    Format { dir: String, got: String },
    #[error("{dir}: shard.json field `command` differs from {first}'s: {why}")]
    Command {
        dir: String,
        first: String,
        why: String,
    },
    #[error("{dir}: shard.json field `fingerprint` differs from {first}'s: {why}")]
    Fingerprint {
        dir: String,
        first: String,
        why: String,
    },
    #[error("{dir}: shard.json field `shard` is {got}, but {first} is one of {count}")]
    Count {
        dir: String,
        first: String,
        got: Shard,
        count: u64,
    },
    #[error("shard {shard} given twice: {a} and {b}")]
    Duplicate { shard: Shard, a: String, b: String },
    #[error("shards missing: {0}")]
    Missing(String),
    #[error("{dir}: shard {shard} lacks flights {ids} of the matrix")]
    MissingFlights {
        dir: String,
        shard: Shard,
        ids: String,
    },
    #[error("{dir}: shard {shard} holds flights {ids} that are not its own (or twice)")]
    ExtraFlights {
        dir: String,
        shard: Shard,
        ids: String,
    },
}

/// Check that `shards` (directory name, manifest) are one campaign's, complete, each once.
pub fn check_set(shards: &[(String, Manifest)]) -> Result<(), MergeError> {
    let Some((first, m0)) = shards.first() else {
        return Err(MergeError::None);
    };
    for (dir, m) in shards {
        if m.format != FORMAT {
            return Err(MergeError::Format {
                dir: dir.clone(),
                got: m.format.clone(),
            });
        }
        if m.command != m0.command {
            return Err(MergeError::Command {
                dir: dir.clone(),
                first: first.clone(),
                why: command_difference(&m0.command, &m.command),
            });
        }
        if let Some(why) = fingerprint_difference(&m0.fingerprint, &m.fingerprint) {
            return Err(MergeError::Fingerprint {
                dir: dir.clone(),
                first: first.clone(),
                why,
            });
        }
        if m.shard.count != m0.shard.count {
            return Err(MergeError::Count {
                dir: dir.clone(),
                first: first.clone(),
                got: m.shard,
                count: m0.shard.count,
            });
        }
    }
    let mut by_index: BTreeMap<u64, &str> = BTreeMap::new();
    for (dir, m) in shards {
        if let Some(a) = by_index.insert(m.shard.index, dir) {
            return Err(MergeError::Duplicate {
                shard: m.shard,
                a: a.to_string(),
                b: dir.clone(),
            });
        }
    }
    let missing: Vec<String> = (0..m0.shard.count)
        .filter(|k| !by_index.contains_key(k))
        .map(|k| format!("{k}/{}", m0.shard.count))
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing(listed(&missing)));
    }
    Ok(())
}

/// Check that a shard holds exactly its own flights of `cases`, each once.
pub fn check_flights(dir: &str, m: &Manifest, cases: &[Case]) -> Result<(), MergeError> {
    let want: Vec<u64> = m.shard.select(cases).iter().map(|c| c.id).collect();
    let mut have = m.flights.clone();
    have.sort_unstable();
    let mut extra: Vec<String> = have
        .windows(2)
        .filter(|w| w[0] == w[1])
        .map(|w| w[0].to_string())
        .collect();
    have.dedup();
    extra.extend(
        have.iter()
            .filter(|id| want.binary_search(id).is_err())
            .map(u64::to_string),
    );
    if !extra.is_empty() {
        return Err(MergeError::ExtraFlights {
            dir: dir.into(),
            shard: m.shard,
            ids: listed(&extra),
        });
    }
    let missing: Vec<String> = want
        .iter()
        .filter(|id| have.binary_search(id).is_err())
        .map(u64::to_string)
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::MissingFlights {
            dir: dir.into(),
            shard: m.shard,
            ids: listed(&missing),
        });
    }
    Ok(())
}

/// At most ten items, then how many more.
fn listed(items: &[String]) -> String {
    let mut s = items
        .iter()
        .take(10)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if items.len() > 10 {
        s.push_str(&format!(" and {} more", items.len() - 10));
    }
    s
}

fn command_difference(a: &Normalized, b: &Normalized) -> String {
    if a.prefix != b.prefix {
        return format!("`{}` against `{}`", a.prefix.join(" "), b.prefix.join(" "));
    }
    if a.output != b.output {
        return "the output directory is named differently".into();
    }
    let at = a
        .args
        .iter()
        .zip(&b.args)
        .position(|(x, y)| x != y)
        .unwrap_or(a.args.len().min(b.args.len()));
    format!(
        "argument {} is `{}` against `{}`",
        at + 1,
        a.args.get(at).map_or("(none)", String::as_str),
        b.args.get(at).map_or("(none)", String::as_str)
    )
}

/// The first entry whose digest differs or that one side lacks.
pub fn fingerprint_difference(
    a: &BTreeMap<String, String>,
    b: &BTreeMap<String, String>,
) -> Option<String> {
    for (k, v) in a {
        match b.get(k) {
            None => return Some(format!("`{k}` is missing")),
            Some(w) if w != v => return Some(format!("`{k}` is {w}, against {v}")),
            _ => {}
        }
    }
    b.keys()
        .find(|k| !a.contains_key(*k))
        .map(|k| format!("`{k}` is extra"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::matrix::{Matrix, Variant};
    use crate::pilot::decision::Rule;

    fn cases() -> Vec<Case> {
        Matrix {
            starts: vec!["I".into(), "II".into()],
            winds: vec!["uniform:0".parse().unwrap()],
            rules: vec![Rule::Paper, Rule::Expected],
            learning: vec![false],
            seeds: 3,
            jitter_m: 1.0,
            variants: vec![Variant::base()],
        }
        .cases()
    }

    fn words(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    fn manifest(k: u64, n: u64) -> Manifest {
        let line = CommandLine::from_argv(&words(&format!(
            "leeway eval m.toml --seeds 3 -o out{k} --shard {k}/{n}"
        )));
        Manifest {
            format: FORMAT.into(),
            shard: Shard { index: k, count: n },
            command: line.normalized(),
            fingerprint: BTreeMap::from([("mission".into(), "sha256:ab".into())]),
            flights: Shard { index: k, count: n }
                .select(&cases())
                .iter()
                .map(|c| c.id)
                .collect(),
            fly_wall_s: 1.0,
            workers: 1,
        }
    }

    #[test]
    fn shards_parse_and_cover_every_case_once() {
        assert_eq!(
            "2/5".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 5 }
        );
        for bad in ["5/5", "1", "a/3", "0/0", "-1/3"] {
            let e = bad.parse::<Shard>().unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        let all = cases();
        let mut seen: Vec<u64> = (0..5)
            .flat_map(|k| Shard { index: k, count: 5 }.select(&all))
            .map(|c| c.id)
            .collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..all.len() as u64).collect::<Vec<_>>());
        // Seed-major cases: with fewer shards than rows, each shard has the first seed.
        let first = Shard { index: 1, count: 2 }.select(&all);
        assert!(first.iter().any(|c| c.seed == 1));
    }

    #[test]
    fn the_command_without_shard_and_output_comes_back_with_another_output() {
        for (given, merged) in [
            (
                "leeway eval m.toml -o a --seeds 3 --shard 1/4",
                "leeway eval m.toml -o OUT --seeds 3",
            ),
            (
                "leeway eval m.toml --shard=1/4 --output=a --seeds 3",
                "leeway eval m.toml --output=OUT --seeds 3",
            ),
            (
                "leeway eval m.toml --output a --seeds 3",
                "leeway eval m.toml --output OUT --seeds 3",
            ),
            ("leeway eval m.toml -oa", "leeway eval m.toml -oOUT"),
        ] {
            let n = CommandLine::from_argv(&words(given)).normalized();
            assert_eq!(n.with_output("OUT").shell(), merged, "{given}");
        }
        let line = CommandLine {
            prefix: vec!["leeway".into(), "eval".into()],
            args: vec!["--vary".into(), "tail 0.1:it's".into()],
        };
        assert_eq!(line.shell(), r"leeway eval --vary 'tail 0.1:it'\''s'");
    }

    #[test]
    fn a_complete_set_passes_and_each_fault_is_named() {
        let set = |ms: Vec<Manifest>| -> Vec<(String, Manifest)> {
            ms.into_iter()
                .map(|m| (format!("s{}", m.shard.index), m))
                .collect()
        };
        let ok = set(vec![manifest(0, 3), manifest(1, 3), manifest(2, 3)]);
        check_set(&ok).unwrap();
        for (k, m) in &ok {
            check_flights(k, m, &cases()).unwrap();
        }
        let e = check_set(&set(vec![manifest(0, 3), manifest(2, 3)])).unwrap_err();
        assert_eq!(e.to_string(), "shards missing: 1/3");
        let mut twice = ok.clone();
        twice.push(("again".into(), manifest(1, 3)));
        let e = check_set(&twice).unwrap_err().to_string();
        assert_eq!(e, "shard 1/3 given twice: s1 and again");
        let mut other = ok.clone();
        other[2].1.command.args[2] = "4".into();
        let e = check_set(&other).unwrap_err().to_string();
        assert!(
            e.contains("s2: shard.json field `command`") && e.contains("`3` against `4`"),
            "{e}"
        );
        let mut binary = ok.clone();
        binary[1]
            .1
            .fingerprint
            .insert("leeway-sitl".into(), "sha256:cd".into());
        let e = check_set(&binary).unwrap_err().to_string();
        assert!(
            e.contains("field `fingerprint`") && e.contains("`leeway-sitl` is extra"),
            "{e}"
        );
        let mut counts = ok.clone();
        counts[1].1.shard.count = 4;
        let e = check_set(&counts).unwrap_err().to_string();
        assert!(e.contains("field `shard` is 1/4"), "{e}");
        let mut lacking = manifest(1, 3);
        let lost = lacking.flights.remove(1);
        let e = check_flights("s1", &lacking, &cases()).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!("s1: shard 1/3 lacks flights {lost} of the matrix")
        );
        let mut doubled = manifest(1, 3);
        doubled.flights.push(doubled.flights[0]);
        doubled.flights.push(0);
        let e = check_flights("s1", &doubled, &cases()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "s1: shard 1/3 holds flights 1, 0 that are not its own (or twice)"
        );
    }
}
