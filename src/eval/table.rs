//! The evaluation's table: flights grouped into one row per (vehicle variant, start, planning
//! wind, rule), with the mean and spread over seeds, rendered as Markdown and CSV; and, for a
//! sensitivity study, the same rows side by side per variant. Pure: flights in, text out.

use super::job::Ending;
use std::fmt::Write;

/// One flight's summary, as the table needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightSummary {
    /// The vehicle variant's label.
    pub variant: String,
    pub start: String,
    pub wind: String,
    pub rule: String,
    pub seed: u64,
    pub ending: Ending,
    /// Simulated time at the end, s.
    pub time_s: f64,
    pub closest_m: f64,
    pub closest_at_s: f64,
    pub min_agl_m: f64,
    pub distance_m: f64,
}

impl FlightSummary {
    /// Time to the goal when it was reached, else time to the closest approach, s.
    pub fn time_to_goal_or_closest(&self) -> f64 {
        if self.ending == Ending::Goal {
            self.time_s
        } else {
            self.closest_at_s
        }
    }
}

/// Mean and spread of a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stat {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (`n - 1` in the denominator); 0 for one value.
    pub sd: f64,
    pub min: f64,
    pub max: f64,
}

impl Stat {
    /// `None` for an empty sample.
    pub fn of(values: &[f64]) -> Option<Stat> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Stat {
            n,
            mean,
            sd,
            min,
            max,
        })
    }

    /// `12.3` for one value, `12.3 ± 0.4` for several.
    pub fn show(&self, decimals: usize) -> String {
        if self.n == 1 {
            format!("{:.*}", decimals, self.mean)
        } else {
            format!("{:.*} ± {:.*}", decimals, self.mean, decimals, self.sd)
        }
    }
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub variant: String,
    pub start: String,
    pub wind: String,
    pub rule: String,
    pub flights: usize,
    /// Flights per ending, in [`Ending::ALL`] order.
    pub endings: [usize; 5],
    pub closest_m: Stat,
    /// Time to the goal or to the closest approach, over all flights.
    pub time_s: Stat,
    /// Time to the goal over the flights that reached it.
    pub goal_time_s: Option<Stat>,
    pub min_agl_m: Stat,
    pub distance_m: Stat,
}

impl Row {
    pub fn reached(&self) -> usize {
        self.endings[0]
    }

    pub fn crashes(&self) -> usize {
        self.endings[1]
    }

    /// Flights the clearance guard stopped above the ground.
    pub fn terrain_holds(&self) -> usize {
        self.endings[4]
    }
}

/// A row's key: (variant, start, planning wind, rule).
pub type RowKey = (String, String, String, String);

/// Group `flights` into rows, in the order of `keys`; a key with no flight gives no row.
pub fn aggregate(keys: &[RowKey], flights: &[FlightSummary]) -> Vec<Row> {
    let mut rows = Vec::new();
    for (variant, start, wind, rule) in keys {
        let fs: Vec<&FlightSummary> = flights
            .iter()
            .filter(|f| {
                &f.variant == variant && &f.start == start && &f.wind == wind && &f.rule == rule
            })
            .collect();
        let stat = |g: &dyn Fn(&FlightSummary) -> f64| {
            Stat::of(&fs.iter().map(|f| g(f)).collect::<Vec<_>>())
        };
        let Some(closest_m) = stat(&|f| f.closest_m) else {
            continue;
        };
        let mut endings = [0; 5];
        for f in &fs {
            let k = Ending::ALL
                .iter()
                .position(|e| *e == f.ending)
                .expect("every ending is listed");
            endings[k] += 1;
        }
        let goal_times: Vec<f64> = fs
            .iter()
            .filter(|f| f.ending == Ending::Goal)
            .map(|f| f.time_s)
            .collect();
        rows.push(Row {
            variant: variant.clone(),
            start: start.clone(),
            wind: wind.clone(),
            rule: rule.clone(),
            flights: fs.len(),
            endings,
            closest_m,
            time_s: stat(&FlightSummary::time_to_goal_or_closest).expect("non-empty"),
            goal_time_s: Stat::of(&goal_times),
            min_agl_m: stat(&|f| f.min_agl_m).expect("non-empty"),
            distance_m: stat(&|f| f.distance_m).expect("non-empty"),
        });
    }
    rows
}

/// `7/10 (70 %)`, or `yes`/`no` for a single flight.
fn reached_cell(r: &Row) -> String {
    if r.flights == 1 {
        return if r.reached() == 1 { "yes" } else { "no" }.into();
    }
    format!(
        "{}/{} ({:.0} %)",
        r.reached(),
        r.flights,
        100.0 * r.reached() as f64 / r.flights as f64
    )
}

/// The endings that occurred, e.g. `goal 97, crash 3`.
pub fn endings_cell(endings: &[usize; 5]) -> String {
    let parts: Vec<String> = Ending::ALL
        .iter()
        .zip(endings)
        .filter(|(_, n)| **n > 0)
        .map(|(e, n)| format!("{} {n}", e.name()))
        .collect();
    parts.join(", ")
}

/// Whether the rows hold more than one vehicle variant.
fn several_variants(rows: &[Row]) -> bool {
    rows.iter().any(|r| r.variant != rows[0].variant)
}

/// The Markdown table (a header line per column, one line per row). Numbers are `mean ± sd`
/// over the row's flights when it has several. A `vehicle` column leads when the rows hold
/// more than one vehicle variant.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::new();
    let lead = several_variants(rows);
    if lead {
        s.push_str("| vehicle ");
    }
    s.push_str("| start | planning wind | rule | reached | closest [m] | time [s] | time to goal [s] | crashes | terrain holds | min AGL [m] | flown [m] | endings |\n");
    if lead {
        s.push_str("| --- ");
    }
    s.push_str("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    for r in rows {
        if lead {
            let _ = write!(s, "| {} ", r.variant);
        }
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.start,
            r.wind,
            r.rule,
            reached_cell(r),
            r.closest_m.show(1),
            r.time_s.show(0),
            r.goal_time_s.map_or("–".to_string(), |t| t.show(0)),
            r.crashes(),
            r.terrain_holds(),
            if r.flights > 1 {
                format!("{} (min {:.2})", r.min_agl_m.show(2), r.min_agl_m.min)
            } else {
                r.min_agl_m.show(2)
            },
            r.distance_m.show(0),
            endings_cell(&r.endings),
        );
    }
    s
}

/// The CSV header of [`csv`].
pub const CSV_HEADER: &str = "vehicle,start,planning_wind,rule,flights,reached,crash,left_area,time_limit,terrain_hold,closest_m_mean,closest_m_sd,closest_m_min,closest_m_max,time_s_mean,time_s_sd,goal_time_s_mean,goal_time_s_sd,min_agl_m_mean,min_agl_m_sd,min_agl_m_min,distance_m_mean,distance_m_sd";

/// The table as CSV (one header line, one line per row; empty cells for undefined values).
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let (gm, gs) = r
            .goal_time_s
            .map_or((String::new(), String::new()), |g| (num(g.mean), num(g.sd)));
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            field(&r.variant),
            field(&r.start),
            field(&r.wind),
            field(&r.rule),
            r.flights,
            r.endings[0],
            r.endings[1],
            r.endings[2],
            r.endings[3],
            r.endings[4],
            num(r.closest_m.mean),
            num(r.closest_m.sd),
            num(r.closest_m.min),
            num(r.closest_m.max),
            num(r.time_s.mean),
            num(r.time_s.sd),
            gm,
            gs,
            num(r.min_agl_m.mean),
            num(r.min_agl_m.sd),
            num(r.min_agl_m.min),
            num(r.distance_m.mean),
            num(r.distance_m.sd),
        );
    }
    s
}

/// The sensitivity table: one line per (start, planning wind, rule), one column per variant
/// (in the order given), each cell `reached % (crashes)` over the row's flights, e.g.
/// `97 % (0)`, and the terrain holds when there were any: `95 % (0, 2 held)`.
pub fn sensitivity_markdown(rows: &[Row], variants: &[String]) -> String {
    let mut s = String::from("| start | planning wind | rule |");
    for v in variants {
        let _ = write!(s, " {v} |");
    }
    s.push_str("\n| --- | --- | --- |");
    s.push_str(&" --- |".repeat(variants.len()));
    s.push('\n');
    let base = rows.iter().filter(|r| r.variant == variants[0]);
    for b in base {
        let _ = write!(s, "| {} | {} | {} |", b.start, b.wind, b.rule);
        for v in variants {
            let cell = rows
                .iter()
                .find(|r| {
                    &r.variant == v && r.start == b.start && r.wind == b.wind && r.rule == b.rule
                })
                .map_or("–".to_string(), |r| {
                    let held = match r.terrain_holds() {
                        0 => String::new(),
                        n => format!(", {n} held"),
                    };
                    format!(
                        "{:.0} % ({}{held})",
                        100.0 * r.reached() as f64 / r.flights as f64,
                        r.crashes()
                    )
                });
            let _ = write!(s, " {cell} |");
        }
        s.push('\n');
    }
    s
}

/// A number with enough digits to recompute the table (millimetres, milliseconds).
pub fn num(v: f64) -> String {
    format!("{v:.3}")
}

/// A CSV field, quoted when it holds a comma, a quote or a line break.
pub fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flight(
        start: &str,
        wind: &str,
        seed: u64,
        ending: Ending,
        t: f64,
        closest: f64,
    ) -> FlightSummary {
        FlightSummary {
            variant: "base".into(),
            start: start.into(),
            wind: wind.into(),
            rule: "paper".into(),
            seed,
            ending,
            time_s: t,
            closest_m: closest,
            closest_at_s: t - 10.0,
            min_agl_m: 4.0 + seed as f64,
            distance_m: 200.0,
        }
    }

    fn key(s: &str, w: &str) -> RowKey {
        ("base".into(), s.into(), w.into(), "paper".into())
    }

    #[test]
    fn stat_is_mean_and_sample_spread() {
        let s = Stat::of(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]).unwrap();
        assert_eq!(s.n, 8);
        assert_eq!(s.mean, 5.0);
        assert!((s.sd - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.min, s.max), (2.0, 9.0));
        assert_eq!(s.show(1), "5.0 ± 2.1");
        let one = Stat::of(&[3.25]).unwrap();
        assert_eq!((one.sd, one.show(1)), (0.0, "3.2".to_string()));
        assert!(Stat::of(&[]).is_none());
    }

    #[test]
    fn rows_group_flights_in_key_order_and_count_endings() {
        let flights = vec![
            flight("I", "terrain:0.4", 1, Ending::Goal, 300.0, 4.0),
            flight("II", "terrain:0.4", 1, Ending::Goal, 280.0, 3.0),
            flight("I", "terrain:0.4", 2, Ending::Crash, 100.0, 60.0),
            flight("I", "terrain:0.4", 3, Ending::Goal, 320.0, 2.0),
        ];
        let keys = [
            key("II", "terrain:0.4"),
            key("I", "terrain:0.4"),
            key("I", "uniform:0"),
        ];
        let rows = aggregate(&keys, &flights);
        assert_eq!(rows.len(), 2, "the key without flights gives no row");
        assert_eq!(rows[0].start, "II");
        let r = &rows[1];
        assert_eq!((r.flights, r.reached(), r.crashes()), (3, 2, 1));
        assert_eq!(r.endings, [2, 1, 0, 0, 0]);
        assert_eq!(r.closest_m.mean, 22.0);
        // Goal flights count their goal time, the crash its closest-approach time.
        assert_eq!(r.time_s.mean, (300.0 + 90.0 + 320.0) / 3.0);
        assert_eq!(r.goal_time_s.unwrap().mean, 310.0);
        assert_eq!(r.min_agl_m.min, 5.0);
        assert_eq!(endings_cell(&r.endings), "goal 2, crash 1");
    }

    #[test]
    fn markdown_and_csv_show_every_row() {
        let flights = vec![
            flight("I", "uniform:0", 1, Ending::Crash, 235.0, 70.0),
            flight("I", "uniform:0", 2, Ending::TimeLimit, 1200.0, 30.0),
            flight("II", "uniform:0", 0, Ending::Goal, 290.0, 4.5),
            flight("III", "uniform:0", 0, Ending::TerrainHold, 150.0, 80.0),
        ];
        let keys = [
            key("I", "uniform:0"),
            key("II", "uniform:0"),
            key("III", "uniform:0"),
        ];
        let rows = aggregate(&keys, &flights);
        let md = markdown(&rows);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 5);
        assert!(
            lines[2].starts_with("| I | uniform:0 | paper | 0/2 (0 %) | 50.0 ± 28.3 |"),
            "{}",
            lines[2]
        );
        assert!(
            lines[2].contains("| – |") && lines[2].ends_with("crash 1, time limit 1 |"),
            "{}",
            lines[2]
        );
        assert!(
            lines[3].starts_with("| II | uniform:0 | paper | yes | 4.5 | 290 | 290 | 0 | 0 |"),
            "{}",
            lines[3]
        );
        // The guard's hold is its own ending, not a crash.
        assert!(
            lines[4].starts_with("| III | uniform:0 | paper | no | 80.0 | 140 | – | 0 | 1 |")
                && lines[4].ends_with("| terrain hold 1 |"),
            "{}",
            lines[4]
        );
        let csv = csv(&rows);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 4);
        let cols: Vec<&str> = lines[1].split(',').collect();
        assert_eq!(cols.len(), CSV_HEADER.split(',').count());
        assert_eq!(
            &cols[..10],
            [
                "base",
                "I",
                "uniform:0",
                "paper",
                "2",
                "0",
                "1",
                "0",
                "1",
                "0"
            ]
        );
        assert_eq!(cols[10], "50.000");
        assert_eq!(cols[16], "", "no goal time without a goal");
        assert_eq!(lines[3].split(',').nth(9), Some("1"), "the terrain hold");
        assert_eq!(field("a,b"), "\"a,b\"");
        assert!(!md.contains("vehicle"), "one variant: no vehicle column");
        assert_eq!(field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }

    #[test]
    fn sensitivity_puts_the_variants_side_by_side() {
        let mut flights = vec![
            flight("I", "terrain:0.4", 1, Ending::Goal, 300.0, 4.0),
            flight("I", "terrain:0.4", 2, Ending::Goal, 300.0, 4.0),
        ];
        let mut heavy = flights.clone();
        heavy[1].ending = Ending::Crash;
        let mut guarded = flights.clone();
        guarded[1].ending = Ending::TerrainHold;
        for f in &mut guarded {
            f.variant = "guarded".into();
        }
        for f in &mut heavy {
            f.variant = "heavy".into();
        }
        flights.extend(heavy);
        flights.extend(guarded);
        let variant =
            |v: &str| -> RowKey { (v.into(), "I".into(), "terrain:0.4".into(), "paper".into()) };
        let keys = [
            key("I", "terrain:0.4"),
            variant("heavy"),
            variant("guarded"),
        ];
        let rows = aggregate(&keys, &flights);
        assert_eq!(rows.len(), 3);
        let md = markdown(&rows);
        assert!(md.starts_with("| vehicle | start |"), "{md}");
        assert!(
            md.contains("| heavy | I | terrain:0.4 | paper | 1/2 (50 %) |"),
            "{md}"
        );
        let t = sensitivity_markdown(&rows, &["base".into(), "heavy".into(), "guarded".into()]);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(
            lines[0],
            "| start | planning wind | rule | base | heavy | guarded |"
        );
        assert_eq!(
            lines[2],
            "| I | terrain:0.4 | paper | 100 % (0) | 50 % (1) | 50 % (0, 1 held) |"
        );
        assert_eq!(lines.len(), 3);
    }
}
