//! The report against synthetic bags with known signals (see `support`): the summary's
//! statistics against their analytic values, drop detection, deadline misses, and the
//! figures' files.

mod support;

use std::f64::consts::SQRT_2;
use std::path::Path;
use std::process::Command;

use pneumarm_report::recording::Side;
use pneumarm_report::summary::Stats;
use pneumarm_report::{read_recording, run, summarize, Options, Summary};
use support::*;

fn summary_of(bag: &Path) -> Summary {
    summarize(&read_recording(bag).unwrap(), &Options::default())
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

fn stats_close(s: Option<&Stats>, n: usize, min: f64, mean: f64, max: f64, what: &str) {
    let s = s.unwrap_or_else(|| panic!("{what}: no statistics"));
    assert_eq!(s.n, n, "{what}: samples");
    close(s.min, min, 1e-9, &format!("{what} min"));
    close(s.mean, mean, 1e-9, &format!("{what} mean"));
    close(s.max, max, 1e-9, &format!("{what} max"));
}

fn check_pass(s: &Summary, figure_starts: &str) -> Option<bool> {
    s.paper_comparison
        .iter()
        .find(|c| c.figure.starts_with(figure_starts))
        .unwrap_or_else(|| panic!("no check {figure_starts}"))
        .pass
}

/// Samples of the synthetic run in [a, b) s (one per control period).
fn samples(a: f64, b: f64) -> usize {
    ((b - a) * 100.0).round() as usize
}

#[test]
fn held_run_summary_matches_the_analytic_values() {
    let dir = scratch("held");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let s = summary_of(&bag);

    // Time origin and phases.
    close(s.t0_s, BASE_S, 1e-9, "t0");
    close(s.duration_s, 89.99, 1e-9, "duration");
    assert_eq!(s.phases.len(), PHASES.len());
    for (i, (p, (phase, label, start))) in s.phases.iter().zip(PHASES).enumerate() {
        assert_eq!((p.phase, p.label.as_str()), (phase, label));
        close(p.start_s, start, 1e-9, "phase start");
        let end = PHASES.get(i + 1).map_or(89.99, |n| n.2);
        close(p.end_s, end, 1e-9, "phase end");
    }
    let carrying = s.carrying.expect("a carrying window");
    close(
        carrying.start_s,
        RAMP_END_S,
        1e-9,
        "carrying start = end of the F* ramp",
    );
    close(
        carrying.end_s,
        RELEASE_S,
        1e-9,
        "carrying end = start of RELEASE",
    );
    assert_eq!(s.lifting.len(), 2);

    // Tracking error: A·sin(2π t) over whole periods: max |e| = A, RMS = A/√2.
    let n_carry = samples(RAMP_END_S, RELEASE_S);
    for arm in Side::BOTH {
        let a = arm.index();
        let t = s.tracking_error.get(arm);
        for i in 0..3 {
            let amp = POS_AMP_MM[a][i];
            let c = t.carrying.get(i).unwrap();
            assert_eq!(c.n, n_carry);
            close(c.max_abs, amp, 1e-9, "carrying max |e|");
            close(c.rms, amp / SQRT_2, 1e-9, "carrying rms");
            let w = t.whole_run.get(i).unwrap();
            assert_eq!(w.n, STEPS);
            if i == 1 {
                // Plus the 60 mm release bump over 200 of 9000 samples (two whole periods).
                close(
                    w.max_abs,
                    amp + RELEASE_BUMP_MM,
                    1e-9,
                    "whole-run max |e_y|",
                );
                let ms = amp * amp / 2.0 + RELEASE_BUMP_MM.powi(2) * 200.0 / STEPS as f64;
                close(w.rms, ms.sqrt(), 1e-9, "whole-run rms e_y");
            } else {
                close(w.max_abs, amp, 1e-9, "whole-run max |e|");
                close(w.rms, amp / SQRT_2, 1e-9, "whole-run rms");
            }
        }
        // Orientation: about z only.
        let rz = t.carrying.get(5).unwrap();
        close(rz.max_abs, ROT_AMP_MRAD[a], 1e-9, "max |e_rz|");
        close(rz.rms, ROT_AMP_MRAD[a] / SQRT_2, 1e-9, "rms e_rz");
        for i in [3, 4] {
            close(t.whole_run.get(i).unwrap().max_abs, 0.0, 1e-9, "e_rx, e_ry");
        }
    }

    // Grip while carrying, lift force during LIFT: mean ± amp·sin over whole periods.
    for arm in Side::BOTH {
        let (m, a) = GRIP[arm.index()];
        stats_close(
            s.grip_force_n.get(arm).as_ref(),
            n_carry,
            m - a,
            m,
            m + a,
            "grip",
        );
        let (m, a) = LIFT[arm.index()];
        stats_close(
            s.lift_force_z_n.get(arm).as_ref(),
            samples(16.0, 36.0) + samples(56.0, 66.0),
            m - a,
            m,
            m + a,
            "lift",
        );
    }

    // The ball: held, back on the stand 2 mm along x and 1 mm along y off its start.
    let b = &s.ball;
    assert_eq!(b.verdict, "held");
    assert_eq!(b.dropped, Some(false));
    assert_eq!(b.carrying_samples_checked, n_carry);
    assert_eq!((b.not_between_hands_samples, b.below_stand_samples), (0, 0));
    assert_eq!(b.start_m, Some(BALL_START));
    let e = b.final_error_mm.unwrap();
    close(e[0], 2.0, 1e-9, "final error x");
    close(e[1], 1.0, 1e-9, "final error y");
    close(e[2], 0.0, 1e-9, "final error z");
    close(
        b.final_error_norm_mm.unwrap(),
        5f64.sqrt(),
        1e-9,
        "final error",
    );

    // Every set point on time.
    let d = &s.deadline;
    assert_eq!((d.setpoints, d.plant_states), (STEPS, STEPS));
    assert_eq!(
        (d.gap_events, d.missed_periods, d.stale_setpoints, d.misses),
        (0, 0, 0, 0)
    );
    close(d.max_gap_s.unwrap(), T, 1e-9, "max gap");
    close(d.max_staleness_s.unwrap(), 0.0, 1e-12, "max staleness");

    // Air: the last /air_supply's total, over the task's duration (t0 to its stamp).
    let air = s.air_consumption.expect("air consumption");
    close(
        air.normal_litres,
        AIR_FLOW_NL_PER_MIN * LAST_AIR_S / 60.0,
        1e-9,
        "air drawn",
    );
    close(
        air.mean_flow_normal_litres_per_min.unwrap(),
        AIR_FLOW_NL_PER_MIN,
        1e-9,
        "mean flow",
    );
    close(air.supply_pressure_pa, SUPPLY_PA, 0.0, "supply pressure");
    assert_eq!(s.message_counts["/air_supply"], STEPS / 5);

    // The paper's figures: this run was built to match them.
    for c in &s.paper_comparison {
        assert_eq!(c.pass, Some(true), "{c:?}");
    }
    assert_eq!(s.paper_comparison.len(), 6);

    // The JSON carries the definitions and the same numbers.
    let json: serde_json::Value = serde_json::from_str(&s.to_json()).unwrap();
    for key in [
        "carrying",
        "drop",
        "deadline_miss",
        "tracking_error",
        "grip_force",
    ] {
        assert!(
            json["definitions"][key].as_str().unwrap().len() > 20,
            "{key}"
        );
    }
    close(
        json["tracking_error"]["right"]["carrying"]["y_mm"]["max_abs"]
            .as_f64()
            .unwrap(),
        POS_AMP_MM[1][1],
        1e-9,
        "JSON",
    );
    assert_eq!(json["ball"]["verdict"], "held");
    assert!(json["air_consumption"]["normal_litres"].as_f64().unwrap() > 0.0);
    assert!(
        json["definitions"]["air_consumption"]
            .as_str()
            .unwrap()
            .len()
            > 20
    );
}

/// A bag from before the plant published `/air_supply`: the summary says so (null) and the
/// text says n/a; nothing else changes.
#[test]
fn bag_without_air_supply_has_null_air_consumption() {
    let dir = scratch("no_air");
    let bag = dir.join("bag");
    write_run(
        &bag,
        &Scenario {
            no_air_supply: true,
            ..Default::default()
        },
    );
    let out = dir.join("out");
    let report = run(&bag, &out, &Options::default()).unwrap();
    let s = &report.summary;
    assert_eq!(s.air_consumption, None);
    assert!(!s.message_counts.contains_key("/air_supply"));
    assert_eq!(s.ball.verdict, "held");
    close(s.duration_s, 89.99, 1e-9, "duration");
    assert!(
        s.to_text()
            .contains("air drawn from the supply: n/a (no /air_supply in the bag)"),
        "{}",
        s.to_text()
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["air_consumption"], serde_json::Value::Null);
}

/// A bag whose recorder was killed: its file cut in the middle of a chunk. The report reads
/// every complete chunk before the cut (as a streaming reader does) instead of refusing it.
#[test]
fn a_bag_cut_short_is_read_up_to_its_last_complete_chunk() {
    let dir = scratch("cut_short");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let whole = run(&bag, &dir.join("whole"), &Options::default()).unwrap();
    let mcap = std::fs::read_dir(&bag)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let bytes = std::fs::read(&mcap).unwrap();
    std::fs::write(&mcap, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let cut = run(&bag, &dir.join("cut"), &Options::default()).unwrap();
    let count = |r: &pneumarm_report::Report| -> usize { r.summary.message_counts.values().sum() };
    println!(
        "whole: {} messages over {:.2} s; cut at 60 %: {} over {:.2} s",
        count(&whole),
        whole.summary.duration_s,
        count(&cut),
        cut.summary.duration_s
    );
    assert!(count(&cut) > 0 && count(&cut) < count(&whole));
    assert!(cut.summary.duration_s < whole.summary.duration_s);
}

#[test]
fn ball_dropped_while_lifting_is_detected() {
    let dir = scratch("dropped");
    let bag = dir.join("bag");
    write_run(
        &bag,
        &Scenario {
            drop_at: Some(30.0),
            ..Default::default()
        },
    );
    let s = summary_of(&bag);
    let b = &s.ball;
    assert_eq!(b.verdict, "dropped");
    assert_eq!(b.dropped, Some(true));
    // Out of the hands once it has fallen a ball radius (≈ 0.15 s), before it sinks 5 cm
    // below the stand's height (≈ 0.2 s).
    let v = b.first_violation.as_ref().unwrap();
    assert!(v.t_s > 30.1 && v.t_s < 30.2, "{v:?}");
    assert!(v.reason.contains("off the line"), "{v:?}");
    assert!(b.not_between_hands_samples > 0 && b.below_stand_samples > 0);
    close(b.min_z_m.unwrap(), 0.11, 1e-12, "on the floor");
    close(b.final_error_mm.unwrap()[2], -290.0, 1e-9, "final error z");
    assert_eq!(check_pass(&s, "ball"), Some(false));
    // The rest of the run is as before.
    assert_eq!(check_pass(&s, "grip"), Some(true));
}

#[test]
fn ball_knocked_off_the_stand_before_the_grasp_is_a_drop() {
    let dir = scratch("off_stand");
    let bag = dir.join("bag");
    write_run(
        &bag,
        &Scenario {
            drop_at: Some(5.0),
            ..Default::default()
        },
    );
    let s = summary_of(&bag);
    let b = &s.ball;
    assert_eq!(b.dropped, Some(true));
    // Found by the height rule, outside the carrying window: 5 cm fall ≈ 0.10 s.
    let v = b.first_violation.as_ref().unwrap();
    assert!(v.t_s > 5.09 && v.t_s < 5.12, "{v:?}");
    assert!(v.reason.contains("below its start"), "{v:?}");
    // And never between the hands while carrying: it lies on the floor.
    assert_eq!(b.not_between_hands_samples, samples(RAMP_END_S, RELEASE_S));
}

#[test]
fn deadline_misses_count_gaps_and_stale_setpoints() {
    let dir = scratch("deadline");
    let bag = dir.join("bag");
    write_run(
        &bag,
        &Scenario {
            // Three set points missing in a row: one 40 ms gap, 3 periods without.
            missing_setpoints: vec![3000, 3001, 3002],
            // One set point arriving after the plant moved on: stale by one period.
            late_setpoints: vec![5000],
            ..Default::default()
        },
    );
    let d = summary_of(&bag).deadline;
    assert_eq!(d.setpoints, STEPS - 3);
    assert_eq!(d.gap_events, 1);
    assert_eq!(d.missed_periods, 3);
    assert_eq!(d.stale_setpoints, 1);
    assert_eq!(d.misses, 4);
    close(d.max_gap_s.unwrap(), 4.0 * T, 1e-12, "max gap");
    close(d.max_staleness_s.unwrap(), T, 1e-12, "max staleness");
}

/// The PNG's width and height from its IHDR chunk, after checking the signature.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    (w, h)
}

/// A simple well-formedness check: tags balance, one root element named `svg`.
fn check_svg(text: &str) -> usize {
    let mut rest = text.trim_start();
    if rest.starts_with("<?xml") {
        rest = &rest[rest.find("?>").expect("end of the XML declaration") + 2..];
    }
    assert!(rest.trim_start().starts_with("<svg"), "root is not svg");
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut elements = 0;
    while let Some(i) = rest.find('<') {
        rest = &rest[i..];
        if rest.starts_with("<!--") {
            rest = &rest[rest.find("-->").expect("comment end") + 3..];
            continue;
        }
        let end = rest.find('>').expect("unclosed tag");
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "unbalanced </{name}>"
            );
            continue;
        }
        let name: String = tag
            .chars()
            .take_while(|c| !c.is_whitespace() && *c != '/')
            .collect();
        assert!(!name.is_empty(), "empty tag");
        if stack.is_empty() {
            roots += 1;
            assert_eq!(name, "svg");
        }
        elements += 1;
        if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed elements: {stack:?}");
    assert_eq!(roots, 1);
    assert!(rest.trim().is_empty(), "text after the root element");
    elements
}

#[test]
fn figures_are_valid_png_and_svg() {
    let dir = scratch("figures");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let out = dir.join("out");
    let report = run(&bag, &out, &Options::default()).unwrap();
    assert_eq!(report.files.len(), 7);
    for (name, size, texts) in [
        (
            "fig10_tracking_error",
            (1600, 1000),
            &["left arm: e = y - y_m, position", "e (mrad)", "e_y"][..],
        ),
        (
            "fig11_hand_forces",
            (1400, 1000),
            &["right hand: force", "F*_y", "F (N)"][..],
        ),
        (
            "chamber_pressures",
            (1600, 1600),
            &["left arm: actuator 3, wrist (s4)", "right_s1_p2", "kPa"][..],
        ),
    ] {
        let png_bytes = std::fs::read(out.join(format!("{name}.png"))).unwrap();
        assert_eq!(png_size(&png_bytes), size, "{name}.png");
        // Decodes, and is a drawing: white background, some pixels of each kind.
        let mut decoder = png::Decoder::new(std::io::Cursor::new(&png_bytes[..]))
            .read_info()
            .unwrap();
        let mut buf = vec![0; decoder.output_buffer_size().unwrap()];
        let info = decoder.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), size);
        let px = &buf[..info.buffer_size()];
        let pixels = px.len() / 3;
        let white = px.chunks(3).filter(|p| p == &[255, 255, 255]).count();
        let dark = px.chunks(3).filter(|p| p.iter().all(|c| *c < 100)).count();
        let shaded = px.chunks(3).filter(|p| p == &[199, 233, 192]).count(); // LIFT
        assert!(
            white > pixels / 5 && white < pixels * 19 / 20,
            "{name}: {white}/{pixels} white"
        );
        assert!(
            dark > pixels / 500,
            "{name}: {dark} dark pixels (axes, text)"
        );
        assert!(shaded > pixels / 50, "{name}: {shaded} LIFT-shaded pixels");

        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(check_svg(&svg) > 100, "{name}.svg has few elements");
        assert!(
            svg.contains(&format!("width=\"{}\"", size.0)),
            "{name}.svg width"
        );
        for t in texts.iter().chain(&["t (s)", "lift", "release"]) {
            assert!(svg.contains(t), "{name}.svg lacks the text {t:?}");
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["ball"]["verdict"], "held");
}

#[test]
fn cli_writes_into_the_bags_parent_folder_by_default() {
    let dir = scratch("cli");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg(&bag)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ball: held"), "{stdout}");
    assert!(stdout.contains("deadline misses: 0"), "{stdout}");
    let air = format!(
        "air drawn from the supply: {:.1} normal litres (mean {:.1} Nl/min)",
        AIR_FLOW_NL_PER_MIN * LAST_AIR_S / 60.0,
        AIR_FLOW_NL_PER_MIN
    );
    assert!(stdout.contains(&air), "{stdout}");
    assert!(stdout.contains("[PASS] ball: paper no drop"), "{stdout}");
    for f in [
        "fig10_tracking_error.png",
        "fig10_tracking_error.svg",
        "fig11_hand_forces.png",
        "fig11_hand_forces.svg",
        "chamber_pressures.png",
        "chamber_pressures.svg",
        "summary.json",
    ] {
        assert!(dir.join(f).is_file(), "{f} not in the run folder");
    }
}

/// `--run-config FILE` (the launcher's run_config.json) is recorded verbatim as the summary's
/// `configuration` and named in the text; without it `configuration` is null; a file that is
/// not a JSON object is a usage error naming it.
#[test]
fn cli_records_the_run_configuration() {
    let dir = scratch("run_config");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let config = serde_json::json!({
        "structure": "paper",
        "plant_params": "params/plant.yaml",
        "overrides": {"sac_controller": {"joint_torque_feedforward_gain": 0.0}},
    });
    let file = dir.join("run_config.json");
    std::fs::write(&file, config.to_string()).unwrap();
    let report = |extra: &[&std::ffi::OsStr]| {
        Command::new(env!("CARGO_BIN_EXE_report"))
            .arg(&bag)
            .args(extra)
            .output()
            .unwrap()
    };
    let out = report(&["--run-config".as_ref(), file.as_os_str()]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("configuration: structure the paper's")
            && stdout.contains("params/plant.yaml"),
        "{stdout}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["configuration"], config);

    let out = report(&[]);
    assert!(out.status.success());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["configuration"], serde_json::Value::Null);

    let bad = dir.join("bad.json");
    std::fs::write(&bad, "[1, 2]").unwrap();
    let out = report(&["--run-config".as_ref(), bad.as_os_str()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("bad.json"), "{stderr}");
}

#[test]
fn missing_font_is_a_clear_error() {
    let dir = scratch("nofont");
    let bag = dir.join("bag");
    write_run(&bag, &Scenario::default());
    let out = Command::new(env!("CARGO_BIN_EXE_report"))
        .arg(&bag)
        .arg("--out")
        .arg(dir.join("out"))
        .env("PNEUMARM_REPORT_FONT", dir.join("no_such_font.ttf"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("PNEUMARM_REPORT_FONT") && stderr.contains("no_such_font.ttf"),
        "{stderr}"
    );
}
