//! `pneumarm sweep`: a small sweep whole and as two shards merged gives the same runs.csv, its
//! summary.json counts the runs, and the plot is written; bad arguments exit 2.

mod common;

use common::{ok, pneumarm};

#[test]
fn a_sweep_in_two_shards_merges_into_the_whole() {
    let base = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("cli_sweep_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let dir = |n: &str| base.join(n).to_string_lossy().into_owned();
    let whole = ok(
        0,
        &[
            "sweep",
            "--runs",
            "4",
            "--seed",
            "5",
            "--out",
            &dir("whole"),
        ],
    );
    assert!(whole.contains("4 runs in"), "{whole}");
    for k in ["1/2", "2/2"] {
        let name = format!("shard{}", &k[..1]);
        ok(
            0,
            &[
                "sweep",
                "--runs",
                "4",
                "--seed",
                "5",
                "--shard",
                k,
                "--threads",
                "1",
                "--out",
                &dir(&name),
            ],
        );
    }
    let merged = ok(
        0,
        &[
            "sweep",
            "merge",
            &dir("shard1"),
            &dir("shard2"),
            "--out",
            &dir("merged"),
        ],
    );
    assert!(merged.contains("4 runs from 2 slices"), "{merged}");
    let read = |d: &str, f: &str| std::fs::read_to_string(base.join(d).join(f)).unwrap();
    assert_eq!(read("merged", "runs.csv"), read("whole", "runs.csv"));
    let summary: serde_json::Value = serde_json::from_str(&read("whole", "summary.json")).unwrap();
    assert_eq!(summary["runs"], 4);
    assert_eq!(summary["seed"], 5);
    let met = summary["met_all_criteria"].as_u64().unwrap();
    assert_eq!(
        summary["failures"].as_array().unwrap().len() as u64,
        4 - met
    );
    let png = std::fs::read(base.join("whole").join("success.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(read("whole", "success.svg").starts_with("<svg"));

    let bad = pneumarm(0, &["sweep", "--runs", "4"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    assert!(bad.stderr.contains("--out DIR is needed"), "{}", bad.stderr);
    let bad = pneumarm(
        0,
        &["sweep", "--runs", "4", "--shard", "3/2", "--out", &dir("x")],
    );
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    std::fs::remove_dir_all(&base).unwrap();
}
