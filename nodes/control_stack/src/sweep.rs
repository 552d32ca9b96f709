//! A Monte Carlo sweep over the plant's unknowns: N ball tasks in process (the same cores as
//! the nodes, [`crate::ball_run`]), each on a plant whose uncertain values are drawn from the
//! ranges of a YAML file (`params/sweep_ranges.yaml` by default), seeded and repeatable.
//!
//! Run `i` of seed `S` draws from a generator seeded by (S, i) alone, so that a slice of the
//! runs (`--shard K/N`: the runs with `i mod N = K − 1`) gives exactly the rows the whole
//! sweep gives for them, and slices run on other machines merge into the same result.
//!
//! The ranges file: `seed` (the default seed) and `ranges`, a map from a dotted key of the
//! plant's parameters (`ros__parameters` of params/plant.yaml; `*` matches every key at that
//! level, each match drawn on its own) to one of
//! - `uniform: [a, b]`: the value (each element of an array) uniform in [a, b];
//! - `scale: [a, b]`: the shipped value (each element) times a factor uniform in [a, b];
//! - `seed: true`: a fresh integer (the sensor-noise seed);
//! - `ratio_to: SIBLING, uniform: [a, b]`: the value of the key SIBLING of the same parent
//!   (drawn before it in the file) times a factor uniform in [a, b].

use std::collections::BTreeMap;
use std::fmt::Write as _;

use pneumarm_plant::PlantParams;
use pneumarm_task::TaskParams;
use serde_norway::Value;

use crate::ball_run::{self, BallRunResult};
use crate::StackParams;

/// The ranges shipped with pneumarm, `params/sweep_ranges.yaml`.
pub const DEFAULT_RANGES_YAML: &str = include_str!("../../../params/sweep_ranges.yaml");

/// How one parameter is drawn.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// Uniform in [a, b].
    Uniform(f64, f64),
    /// The shipped value times a factor uniform in [a, b].
    Scale(f64, f64),
    /// A fresh integer seed.
    Seed,
    /// A sibling's value (the key of the same parent, drawn before) times a factor uniform
    /// in [a, b]: for a value that is physically tied to another, as a seal's breakaway to
    /// its Coulomb friction.
    Ratio(String, f64, f64),
}

/// The ranges of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranges {
    /// The default seed.
    pub seed: u64,
    /// (dotted key with `*`, draw), in file order.
    pub ranges: Vec<(String, Draw)>,
}

fn bad(what: impl Into<String>) -> String {
    what.into()
}

impl Ranges {
    /// Reads a ranges file. Errors: a key or a draw that is not understood.
    pub fn from_yaml(yaml: &str) -> Result<Ranges, String> {
        let v: Value = serde_norway::from_str(yaml).map_err(|e| format!("ranges: {e}"))?;
        let seed = v.get("seed").and_then(Value::as_u64).unwrap_or(1);
        let map = v
            .get("ranges")
            .and_then(Value::as_mapping)
            .ok_or_else(|| bad("ranges: no `ranges` map"))?;
        let mut ranges = Vec::new();
        for (k, d) in map {
            let key = k
                .as_str()
                .ok_or_else(|| bad(format!("ranges: key {k:?} is not a string")))?;
            let pair = |name: &str| -> Option<Result<(f64, f64), String>> {
                let s = d.get(name)?.as_sequence().cloned().unwrap_or_default();
                let nums: Vec<f64> = s.iter().filter_map(Value::as_f64).collect();
                Some(
                    if nums.len() == 2 && nums[0] <= nums[1] && nums.iter().all(|x| x.is_finite()) {
                        Ok((nums[0], nums[1]))
                    } else {
                        Err(format!(
                            "ranges: {key}: {name} needs [low, high] with low <= high"
                        ))
                    },
                )
            };
            let ratio_to = d.get("ratio_to").and_then(Value::as_str);
            let draw = if let Some(sibling) = ratio_to {
                let (a, b) = pair("uniform")
                    .ok_or_else(|| format!("ranges: {key}: ratio_to needs uniform: [a, b]"))??;
                Draw::Ratio(sibling.to_string(), a, b)
            } else if let Some(r) = pair("uniform") {
                let (a, b) = r?;
                Draw::Uniform(a, b)
            } else if let Some(r) = pair("scale") {
                let (a, b) = r?;
                Draw::Scale(a, b)
            } else if d.get("seed").and_then(Value::as_bool) == Some(true) {
                Draw::Seed
            } else {
                return Err(format!(
                    "ranges: {key}: expected uniform: [a, b], scale: [a, b] or seed: true"
                ));
            };
            ranges.push((key.to_string(), draw));
        }
        Ok(Ranges { seed, ranges })
    }

    /// The shipped ranges.
    pub fn shipped() -> Ranges {
        Ranges::from_yaml(DEFAULT_RANGES_YAML).expect("params/sweep_ranges.yaml is valid")
    }
}

/// A small generator of our own (SplitMix64), seeded per run.
pub(crate) struct Rng(u64);

impl Rng {
    pub(crate) fn for_run(seed: u64, run: u64) -> Rng {
        let mut r = Rng(seed ^ 0x9E37_79B9_7F4A_7C15);
        let _ = r.next();
        r.0 ^= run.wrapping_mul(0xD1B5_4A32_D192_ED03);
        let _ = r.next();
        r
    }

    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The plant file's parameters as a YAML tree (`ros__parameters`).
fn shipped_tree() -> Value {
    let file: Value = serde_norway::from_str(pneumarm_plant::params::DEFAULT_YAML)
        .expect("params/plant.yaml parses");
    file.get("/**")
        .and_then(|v| v.get("ros__parameters"))
        .cloned()
        .expect("params/plant.yaml has /**: ros__parameters")
}

/// Every concrete dotted key that `pattern` matches in `tree`.
fn expand(tree: &Value, pattern: &str) -> Vec<String> {
    fn walk(v: &Value, parts: &[&str], prefix: String, out: &mut Vec<String>) {
        let Some((first, rest)) = parts.split_first() else {
            out.push(prefix);
            return;
        };
        let Some(map) = v.as_mapping() else { return };
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        if *first == "*" {
            for (k, child) in map {
                if let Some(k) = k.as_str() {
                    walk(child, rest, join(k), out);
                }
            }
        } else if let Some(child) = map.get(*first) {
            walk(child, rest, join(first), out);
        }
    }
    let parts: Vec<&str> = pattern.split('.').collect();
    let mut out = Vec::new();
    walk(tree, &parts, String::new(), &mut out);
    out
}

fn get_mut<'a>(tree: &'a mut Value, key: &str) -> Option<&'a mut Value> {
    let mut v = tree;
    for part in key.split('.') {
        v = v.as_mapping_mut()?.get_mut(part)?;
    }
    Some(v)
}

/// One run's plant: the drawn values by concrete key (arrays: one value per element, keys
/// `key[i]`), and the parameters. Errors: a key that matches nothing, a value that is not a
/// number, or drawn values the plant refuses.
pub fn draw_plant(
    ranges: &Ranges,
    seed: u64,
    run: u64,
) -> Result<(BTreeMap<String, f64>, PlantParams), String> {
    let (drawn, yaml) = draw_plant_yaml(ranges, seed, run)?;
    let pp = PlantParams::from_yaml(&yaml).map_err(|e| format!("run {run}: {e}"))?;
    Ok((drawn, pp))
}

/// As [`draw_plant`], the plant as a parameter file (the launcher's `--plant-params`), so that
/// one run of a sweep can be run again over DDS or traced.
pub fn draw_plant_yaml(
    ranges: &Ranges,
    seed: u64,
    run: u64,
) -> Result<(BTreeMap<String, f64>, String), String> {
    let mut tree = shipped_tree();
    let mut rng = Rng::for_run(seed, run);
    let mut drawn = BTreeMap::new();
    for (pattern, draw) in &ranges.ranges {
        let keys = expand(&tree, pattern);
        if keys.is_empty() {
            return Err(format!("ranges: {pattern} matches no plant parameter"));
        }
        for key in keys {
            let sibling_value = match draw {
                Draw::Ratio(sibling, _, _) => {
                    let parent = key.rsplit_once('.').map_or("", |(p, _)| p);
                    let sk = if parent.is_empty() {
                        sibling.clone()
                    } else {
                        format!("{parent}.{sibling}")
                    };
                    let v = get_mut(&mut tree, &sk)
                        .and_then(|v| v.as_f64())
                        .ok_or_else(|| format!("ranges: {key}: no number at {sk}"))?;
                    Some(v)
                }
                _ => None,
            };
            let v = get_mut(&mut tree, &key).expect("expanded from the tree");
            let mut one = |name: String, old: &mut Value, rng: &mut Rng| -> Result<(), String> {
                let x = match draw {
                    Draw::Uniform(a, b) => a + (b - a) * rng.unit(),
                    Draw::Scale(a, b) => {
                        let base = old
                            .as_f64()
                            .ok_or_else(|| format!("ranges: {name} is not a number"))?;
                        base * (a + (b - a) * rng.unit())
                    }
                    Draw::Seed => (rng.next() >> 33) as f64,
                    Draw::Ratio(_, a, b) => {
                        sibling_value.unwrap_or(0.0) * (a + (b - a) * rng.unit())
                    }
                };
                *old = if matches!(draw, Draw::Seed) {
                    Value::from(x as u64)
                } else {
                    Value::from(x)
                };
                drawn.insert(name, x);
                Ok(())
            };
            if let Some(seq) = v.as_sequence_mut() {
                for (i, e) in seq.iter_mut().enumerate() {
                    one(format!("{key}[{i}]"), e, &mut rng)?;
                }
            } else {
                one(key.clone(), v, &mut rng)?;
            }
        }
    }
    let mut file = serde_norway::Mapping::new();
    let mut params = serde_norway::Mapping::new();
    params.insert(Value::from("ros__parameters"), tree);
    file.insert(Value::from("/**"), Value::Mapping(params));
    let yaml = serde_norway::to_string(&Value::Mapping(file)).map_err(|e| e.to_string())?;
    Ok((drawn, yaml))
}

/// One row of a sweep.
#[derive(Debug, Clone)]
pub struct Row {
    /// The run's index in the sweep.
    pub run: u64,
    /// The drawn values.
    pub drawn: BTreeMap<String, f64>,
    /// The outcome, or why the run could not be made.
    pub result: Result<BallRunResult, String>,
}

impl Row {
    /// Held: not dropped, both pads on from the lift to the release.
    pub fn held(&self) -> bool {
        self.result.as_ref().is_ok_and(|r| r.held())
    }

    /// Every criterion of tests/ball_handling.rs met.
    pub fn met_all(&self) -> bool {
        self.result.as_ref().is_ok_and(|r| r.failures().is_empty())
    }

    /// The row as `runs.csv` holds it: the outcome's columns formatted as written.
    pub fn to_csv_row(&self) -> CsvRow {
        let mut outcome: Vec<String> = match &self.result {
            Ok(b) => vec![
                format!("{:.2}", b.max_error() * 1e3),
                format!("{:.1}", b.grip_n.0),
                format!("{:.1}", b.grip_n.1),
                format!("{:.1}", b.air_normal_litres),
            ],
            Err(_) => vec![String::new(); 4],
        };
        outcome.push(self.why());
        CsvRow {
            run: self.run,
            drawn: self.drawn.clone(),
            held: self.held(),
            met_all: self.met_all(),
            outcome,
        }
    }

    /// The criteria missed, `; `-joined (empty: none).
    pub fn why(&self) -> String {
        match &self.result {
            Ok(r) => r.failures().join("; "),
            Err(e) => format!("not run: {e}"),
        }
    }
}

/// Which runs of `n` a shard holds: `Some((k, of))` the k-th (1-based) of `of` slices.
pub fn shard_runs(n: u64, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        None => (0..n).collect(),
        Some((k, of)) => (0..n).filter(|i| i % of == k - 1).collect(),
    }
}

/// Runs `runs` on `threads` threads (at least 1), calling `progress(done, failed)` after
/// each; the rows in run order.
pub fn run(
    ranges: &Ranges,
    seed: u64,
    runs: &[u64],
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<Row> {
    let stack = StackParams::shipped();
    let task = TaskParams::shipped();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicUsize::new(0);
    let mut rows: Vec<Row> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads.max(1))
            .map(|_| {
                s.spawn(|| {
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&r) = runs.get(i) else { break };
                        let row = match draw_plant(ranges, seed, r) {
                            Ok((drawn, pp)) => Row {
                                run: r,
                                drawn,
                                result: ball_run::run(&pp, &stack, &task),
                            },
                            Err(e) => Row {
                                run: r,
                                drawn: BTreeMap::new(),
                                result: Err(e),
                            },
                        };
                        let f = failed.fetch_add(
                            usize::from(!row.met_all()),
                            std::sync::atomic::Ordering::Relaxed,
                        ) + usize::from(!row.met_all());
                        let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        progress(d, f);
                        out.push(row);
                    }
                    out
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a sweep thread panicked"))
            .collect()
    });
    rows.sort_by_key(|r| r.run);
    rows
}

/// The CSV header's fixed columns after the drawn values.
const OUTCOME_COLUMNS: &str =
    "held,met_all_criteria,max_error_mm,grip_min_n,grip_max_n,air_normal_litres,why";

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `runs.csv`: one row per run, the drawn values (columns in key order) and the outcome.
pub fn csv(rows: &[Row]) -> String {
    csv_of_rows(&rows.iter().map(Row::to_csv_row).collect::<Vec<_>>())
}

/// A row read back from `runs.csv` (for `merge`).
#[derive(Debug, Clone, PartialEq)]
pub struct CsvRow {
    /// The run index.
    pub run: u64,
    /// The drawn values.
    pub drawn: BTreeMap<String, f64>,
    /// `held`.
    pub held: bool,
    /// `met_all_criteria`.
    pub met_all: bool,
    /// The rest of the row as written (max error .. why).
    pub outcome: Vec<String>,
}

fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Reads a `runs.csv`. Errors: not one of ours.
pub fn read_csv(text: &str) -> Result<Vec<CsvRow>, String> {
    let mut lines = text.lines();
    let header = split_csv_line(lines.next().ok_or("empty runs.csv")?);
    let n_out = OUTCOME_COLUMNS.split(',').count();
    if header.first().map(String::as_str) != Some("run") || header.len() < 1 + n_out {
        return Err("not a sweep's runs.csv".into());
    }
    let keys = &header[1..header.len() - n_out];
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        let f = split_csv_line(line);
        if f.len() != header.len() {
            return Err(format!(
                "runs.csv line {}: {} fields, not {}",
                i + 2,
                f.len(),
                header.len()
            ));
        }
        let run = f[0]
            .parse()
            .map_err(|_| format!("runs.csv line {}: run", i + 2))?;
        let mut drawn = BTreeMap::new();
        for (k, v) in keys.iter().zip(&f[1..]) {
            if let Ok(x) = v.parse::<f64>() {
                drawn.insert(k.clone(), x);
            }
        }
        let o = &f[1 + keys.len()..];
        rows.push(CsvRow {
            run,
            drawn,
            held: o[0] == "true",
            met_all: o[1] == "true",
            outcome: o[2..].to_vec(),
        });
    }
    Ok(rows)
}

/// Writes rows as one `runs.csv` (the drawn columns of all, in key order).
pub fn csv_of_rows(rows: &[CsvRow]) -> String {
    let mut keys: Vec<&String> = rows.iter().flat_map(|r| r.drawn.keys()).collect();
    keys.sort();
    keys.dedup();
    let mut out = String::from("run");
    for k in &keys {
        let _ = write!(out, ",{}", csv_field(k));
    }
    let _ = writeln!(out, ",{OUTCOME_COLUMNS}");
    for r in rows {
        let _ = write!(out, "{}", r.run);
        for k in &keys {
            match r.drawn.get(*k) {
                Some(v) => {
                    let _ = write!(out, ",{v}");
                }
                None => out.push(','),
            }
        }
        let _ = write!(out, ",{},{}", r.held, r.met_all);
        for o in &r.outcome {
            let _ = write!(out, ",{}", csv_field(o));
        }
        out.push('\n');
    }
    out
}

/// The two drawn parameters that tell failed runs from the others best: the largest
/// |mean(failed) − mean(met)| over the parameter's spread (standard deviation over all
/// runs). `None` without failures, or without two parameters that vary.
pub fn explaining_pair(rows: &[CsvRow]) -> Option<(String, String)> {
    let failed: Vec<&CsvRow> = rows.iter().filter(|r| !r.met_all).collect();
    let met: Vec<&CsvRow> = rows.iter().filter(|r| r.met_all).collect();
    if failed.is_empty() || met.is_empty() {
        return None;
    }
    let mut keys: Vec<&String> = rows.iter().flat_map(|r| r.drawn.keys()).collect();
    keys.sort();
    keys.dedup();
    let mean = |rs: &[&CsvRow], k: &str| {
        let v: Vec<f64> = rs.iter().filter_map(|r| r.drawn.get(k).copied()).collect();
        (v.iter().sum::<f64>() / v.len().max(1) as f64, v)
    };
    let all: Vec<&CsvRow> = rows.iter().collect();
    let mut scored: Vec<(f64, String)> = keys
        .iter()
        .filter(|k| !k.ends_with("noise_seed"))
        .filter_map(|k| {
            let (m, v) = mean(&all, k);
            let sd =
                (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt();
            (sd > 0.0).then(|| {
                let (mf, _) = mean(&failed, k);
                let (mm, _) = mean(&met, k);
                ((mf - mm).abs() / sd, k.to_string())
            })
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut it = scored.into_iter();
    Some((it.next()?.1, it.next()?.1))
}

/// `summary.json`: runs, held, met_all_criteria and the failures (run and why), and the two
/// parameters that explain the failures best.
pub fn summary(rows: &[CsvRow], seed: u64) -> serde_json::Value {
    let failures: Vec<serde_json::Value> = rows
        .iter()
        .filter(|r| !r.met_all)
        .map(|r| {
            serde_json::json!({
                "run": r.run,
                "held": r.held,
                "why": r.outcome.last().cloned().unwrap_or_default(),
                "drawn": r.drawn,
            })
        })
        .collect();
    serde_json::json!({
        "seed": seed,
        "runs": rows.len(),
        "held": rows.iter().filter(|r| r.held).count(),
        "met_all_criteria": rows.iter().filter(|r| r.met_all).count(),
        "explaining_parameters": explaining_pair(rows).map(|(a, b)| vec![a, b]),
        "failures": failures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_runs_draw_depends_on_the_seed_and_its_index_only() {
        let r = Ranges::shipped();
        let (a, pa) = draw_plant(&r, 7, 3).unwrap();
        let (b, _) = draw_plant(&r, 7, 3).unwrap();
        let (c, _) = draw_plant(&r, 7, 4).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        // Each drawn value is inside its range and reached the plant.
        let m = a["ball.mass_kg"];
        assert!((3.2..=4.2).contains(&m), "{m}");
        assert_eq!(pa.ball.mass_kg, m);
        assert!(a.contains_key("actuators.s3.seal_coulomb_pa"), "{a:?}");
        // Shards partition the runs.
        let mut all: Vec<u64> = (1..=3).flat_map(|k| shard_runs(10, Some((k, 3)))).collect();
        all.sort();
        assert_eq!(all, (0..10).collect::<Vec<_>>());
    }

    #[test]
    fn bad_ranges_are_refused() {
        assert!(Ranges::from_yaml("ranges: {ball.mass_kg: {uniform: [2, 1]}}").is_err());
        assert!(Ranges::from_yaml("ranges: {ball.mass_kg: {normal: [2, 1]}}").is_err());
        let r = Ranges::from_yaml("ranges: {ball.nope: {uniform: [1, 2]}}").unwrap();
        assert!(draw_plant(&r, 1, 0).is_err());
    }

    #[test]
    fn csv_rows_read_back_and_the_pair_that_explains_failures() {
        let rows: Vec<CsvRow> = (0..20)
            .map(|i| CsvRow {
                run: i,
                drawn: [
                    ("a".to_string(), i as f64),
                    ("b".to_string(), (i % 2) as f64),
                    ("c".to_string(), 1.0),
                ]
                .into_iter()
                .collect(),
                held: true,
                met_all: i < 15,
                outcome: vec![
                    "1.0".into(),
                    "70".into(),
                    "90".into(),
                    "50".into(),
                    if i < 15 {
                        String::new()
                    } else {
                        "max |e| 31 mm, at 2 s".into()
                    },
                ],
            })
            .collect();
        let text = csv_of_rows(&rows);
        assert_eq!(read_csv(&text).unwrap(), rows);
        assert_eq!(explaining_pair(&rows), Some(("a".into(), "b".into())));
        let s = summary(&rows, 1);
        assert_eq!(s["runs"], 20);
        assert_eq!(s["met_all_criteria"], 15);
        assert_eq!(s["failures"][0]["why"], "max |e| 31 mm, at 2 s");
    }
}
