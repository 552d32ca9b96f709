//! `pneumarm sweep`: the Monte Carlo sweep of [`pneumarm_stack::sweep`] from the command
//! line, with a progress bar, its files (`runs.csv`, `summary.json`, `success.png`/`.svg`),
//! shards and `merge`.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use pneumarm_report::font::{ensure_font, FAMILY};
use pneumarm_stack::sweep::{self, CsvRow, Ranges};

/// `pneumarm sweep --help`.
pub const USAGE: &str = "\
usage: pneumarm sweep --runs N [--ranges FILE] [--seed S] [--shard K/N] [--threads T] --out DIR
       pneumarm sweep merge DIR... --out DIR

Runs N ball tasks in process (the nodes' cores, no DDS), each on a plant whose uncertain values
are drawn from the ranges of FILE (default: the shipped params/sweep_ranges.yaml: the ball's
mass and size, contact friction, seal friction, the valves and pressure loops, the supply,
sensor noise and bias), seeded (S, default the file's) and repeatable. Writes DIR/runs.csv (one
row per run: the drawn values, held, met_all_criteria, max error, grip range, air, why it
failed), DIR/summary.json (runs, held, met_all_criteria, the failures) and DIR/success.png and
.svg (each run over the two drawn parameters that tell the failures apart best).

--shard K/N runs the K-th of N slices of the same seeded draw (run i with i mod N = K - 1), so
that a batch system can spread a large sweep; `merge` joins the slices' DIRs into one result.
--threads T: runs at once (default: the machine's cores).
";

/// A failure: exit status and one line.
pub type Failure = (u8, String);

fn usage(m: impl Into<String>) -> Failure {
    (2, format!("{} (see pneumarm sweep --help)", m.into()))
}

fn runtime(m: impl Into<String>) -> Failure {
    (1, m.into())
}

struct Options {
    runs: u64,
    ranges: Option<PathBuf>,
    seed: Option<u64>,
    shard: Option<(u64, u64)>,
    threads: usize,
    out: PathBuf,
}

fn parse(args: &[String]) -> Result<Options, Failure> {
    let mut o = Options {
        runs: 0,
        ranges: None,
        seed: None,
        shard: None,
        threads: std::thread::available_parallelism().map_or(2, |n| n.get()),
        out: PathBuf::new(),
    };
    let mut it = args.iter();
    let mut out = None;
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| usage(format!("{a} needs a value")))
        };
        match a.as_str() {
            "--runs" => {
                o.runs = value()?
                    .parse()
                    .map_err(|_| usage("--runs needs a whole number"))?
            }
            "--ranges" => o.ranges = Some(PathBuf::from(value()?)),
            "--seed" => {
                o.seed = Some(
                    value()?
                        .parse()
                        .map_err(|_| usage("--seed needs a whole number"))?,
                )
            }
            "--threads" => {
                o.threads = value()?
                    .parse()
                    .ok()
                    .filter(|&t: &usize| t > 0)
                    .ok_or_else(|| usage("--threads needs a number > 0"))?
            }
            "--shard" => {
                let v = value()?;
                let (k, n) = v
                    .split_once('/')
                    .and_then(|(k, n)| Some((k.parse().ok()?, n.parse().ok()?)))
                    .filter(|&(k, n): &(u64, u64)| n > 0 && (1..=n).contains(&k))
                    .ok_or_else(|| {
                        usage(format!("--shard {v:?}: expected K/N with 1 <= K <= N"))
                    })?;
                o.shard = Some((k, n));
            }
            "--out" => out = Some(PathBuf::from(value()?)),
            other => return Err(usage(format!("unknown argument {other:?}"))),
        }
    }
    if o.runs == 0 {
        return Err(usage("--runs N (N > 0) is needed"));
    }
    o.out = out.ok_or_else(|| usage("--out DIR is needed"))?;
    Ok(o)
}

/// Runs `pneumarm sweep ARGS` (the words after `sweep`).
pub fn main(args: &[String]) -> Result<(), Failure> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        print!("{USAGE}");
        return Ok(());
    }
    if args.first().map(String::as_str) == Some("merge") {
        return merge(&args[1..]);
    }
    let o = parse(args)?;
    let ranges = match &o.ranges {
        Some(f) => {
            let text =
                std::fs::read_to_string(f).map_err(|e| usage(format!("{}: {e}", f.display())))?;
            Ranges::from_yaml(&text).map_err(|e| usage(format!("{}: {e}", f.display())))?
        }
        None => Ranges::shipped(),
    };
    let seed = o.seed.unwrap_or(ranges.seed);
    // A bad range shows up in the first draw, before anything runs.
    sweep::draw_plant(&ranges, seed, 0).map_err(usage)?;
    std::fs::create_dir_all(&o.out).map_err(|e| runtime(format!("{}: {e}", o.out.display())))?;
    let runs = sweep::shard_runs(o.runs, o.shard);
    let total = runs.len();
    let terminal = std::io::stderr().is_terminal();
    let start = std::time::Instant::now();
    let last = std::sync::Mutex::new(std::time::Instant::now());
    let progress = |done: usize, failed: usize| {
        let mut last = last.lock().unwrap_or_else(|p| p.into_inner());
        let every = if terminal { 0.2 } else { 10.0 };
        if done < total && last.elapsed().as_secs_f64() < every {
            return;
        }
        *last = std::time::Instant::now();
        let width = 30;
        let filled = done * width / total.max(1);
        let line = format!(
            "[{}{}] {done}/{total} runs, {failed} missed a criterion, {:.0} s",
            "#".repeat(filled),
            ".".repeat(width - filled),
            start.elapsed().as_secs_f64()
        );
        let mut err = std::io::stderr().lock();
        if terminal {
            let _ = write!(err, "\r{line}\x1b[K");
            if done == total {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(err, "{line}");
        }
    };
    let rows = sweep::run(&ranges, seed, &runs, o.threads, &progress);
    let table: Vec<CsvRow> = rows.iter().map(sweep::Row::to_csv_row).collect();
    write_result(&o.out, &table, seed, o.shard)?;
    println!(
        "{} runs in {:.0} s: {} held, {} met every criterion; {}",
        rows.len(),
        start.elapsed().as_secs_f64(),
        rows.iter().filter(|r| r.held()).count(),
        rows.iter().filter(|r| r.met_all()).count(),
        o.out.display()
    );
    Ok(())
}

fn write_result(
    out: &Path,
    rows: &[CsvRow],
    seed: u64,
    shard: Option<(u64, u64)>,
) -> Result<(), Failure> {
    let w = |name: &str, bytes: &[u8]| {
        let p = out.join(name);
        std::fs::write(&p, bytes).map_err(|e| runtime(format!("{}: {e}", p.display())))
    };
    w("runs.csv", sweep::csv_of_rows(rows).as_bytes())?;
    let mut summary = sweep::summary(rows, seed);
    if let Some((k, n)) = shard {
        summary["shard"] = serde_json::json!(format!("{k}/{n}"));
    }
    w(
        "summary.json",
        (serde_json::to_string_pretty(&summary).expect("JSON") + "\n").as_bytes(),
    )?;
    plot(out, rows)
}

fn merge(args: &[String]) -> Result<(), Failure> {
    let mut dirs = Vec::new();
    let mut out = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--out" {
            out = Some(PathBuf::from(
                it.next().ok_or_else(|| usage("--out needs a value"))?,
            ));
        } else {
            dirs.push(PathBuf::from(a));
        }
    }
    let out = out.ok_or_else(|| usage("--out DIR is needed"))?;
    if dirs.is_empty() {
        return Err(usage("merge needs the sweep DIRs to join"));
    }
    let mut rows: Vec<CsvRow> = Vec::new();
    let mut seed = None;
    for d in &dirs {
        let text = std::fs::read_to_string(d.join("runs.csv"))
            .map_err(|e| runtime(format!("{}: {e}", d.join("runs.csv").display())))?;
        rows.extend(sweep::read_csv(&text).map_err(|e| runtime(format!("{}: {e}", d.display())))?);
        let s: serde_json::Value = std::fs::read_to_string(d.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let this = s["seed"].as_u64();
        if seed.is_some() && this != seed {
            return Err(runtime(format!(
                "{}: seed {this:?}, not {seed:?} as the others: not slices of one sweep",
                d.display()
            )));
        }
        seed = this;
    }
    rows.sort_by_key(|r| r.run);
    if let Some(w) = rows.windows(2).find(|w| w[0].run == w[1].run) {
        return Err(runtime(format!("run {} is in two of the slices", w[0].run)));
    }
    std::fs::create_dir_all(&out).map_err(|e| runtime(format!("{}: {e}", out.display())))?;
    write_result(&out, &rows, seed.unwrap_or(0), None)?;
    println!(
        "{} runs from {} slices: {} held, {} met every criterion; {}",
        rows.len(),
        dirs.len(),
        rows.iter().filter(|r| r.held).count(),
        rows.iter().filter(|r| r.met_all).count(),
        out.display()
    );
    Ok(())
}

const SIZE: (u32, u32) = (1000, 750);

/// Each run as a point over the two parameters that explain the failures best (or the first
/// two drawn, when every run met the criteria): green met every criterion, orange held but
/// missed one, red dropped.
fn plot(out: &Path, rows: &[CsvRow]) -> Result<(), Failure> {
    let (x, y) = match sweep::explaining_pair(rows) {
        Some(p) => p,
        None => {
            let mut keys: Vec<&String> = rows
                .iter()
                .flat_map(|r| r.drawn.keys())
                .filter(|k| !k.ends_with("noise_seed"))
                .collect();
            keys.sort();
            keys.dedup();
            match (keys.first(), keys.get(1)) {
                (Some(a), Some(b)) => ((*a).clone(), (*b).clone()),
                _ => return Ok(()),
            }
        }
    };
    ensure_font().map_err(|e| runtime(e.to_string()))?;
    let pts: Vec<(f64, f64, u8)> = rows
        .iter()
        .filter_map(|r| {
            let k = if r.met_all {
                0
            } else if r.held {
                1
            } else {
                2
            };
            Some((*r.drawn.get(&x)?, *r.drawn.get(&y)?, k))
        })
        .collect();
    let (w, h) = SIZE;
    let mut rgb = vec![0u8; w as usize * h as usize * 3];
    draw_points(
        BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
        &pts,
        &x,
        &y,
        rows.len(),
    )
    .map_err(runtime)?;
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc.write_header().map_err(|e| runtime(e.to_string()))?;
        wr.write_image_data(&rgb)
            .map_err(|e| runtime(e.to_string()))?;
    }
    std::fs::write(out.join("success.png"), png_bytes).map_err(|e| runtime(e.to_string()))?;
    let mut svg = String::new();
    draw_points(
        SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
        &pts,
        &x,
        &y,
        rows.len(),
    )
    .map_err(runtime)?;
    std::fs::write(out.join("success.svg"), svg).map_err(|e| runtime(e.to_string()))?;
    Ok(())
}

fn draw_points<DB: DrawingBackend>(
    area: DrawingArea<DB, plotters::coord::Shift>,
    pts: &[(f64, f64, u8)],
    x: &str,
    y: &str,
    n: usize,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    area.fill(&WHITE).map_err(e)?;
    let span = |f: fn(&(f64, f64, u8)) -> f64| {
        let lo = pts.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = pts.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        let pad = ((hi - lo) * 0.05).max(1e-9 * hi.abs().max(1.0));
        (lo - pad)..(hi + pad)
    };
    let met = pts.iter().filter(|p| p.2 == 0).count();
    let mut chart = ChartBuilder::on(&area)
        .caption(
            format!("{n} runs: {met} met every criterion (green), held but missed one (orange), dropped (red)"),
            (FAMILY, 20),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(span(|p| p.0), span(|p| p.1))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x)
        .y_desc(y)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .draw()
        .map_err(e)?;
    let colors = [
        RGBColor(40, 160, 60),
        RGBColor(240, 150, 20),
        RGBColor(210, 30, 30),
    ];
    for k in 0..3u8 {
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| p.2 == k)
                    .map(|p| Circle::new((p.0, p.1), 5, colors[k as usize].filled())),
            )
            .map_err(e)?;
    }
    area.present().map_err(e)?;
    Ok(())
}
