//! pneumarm_interfaces against rosbags, an independent Python implementation of ROS 2 CDR and
//! of the standard message definitions (its ROS 2 Humble type store).
//!
//! Every generated type's samples (as JSON and as our CDR bytes), FIELDS, SCHEMA and TYPE_HASH
//! go to `tests/python/rosbags_crosscheck.py`, which rebuilds each sample with rosbags' classes,
//! serializes it and compares the bytes with ours, decodes our bytes and compares the values,
//! checks our copies of the standard .msg files against the store, and compares our RIHS01
//! type hashes with rosbags' `hash_rihs01` (its ROS 2 Jazzy store, with `pneumarm_msgs`
//! registered from the .msg files). See the script.

use pneumarm_interfaces::all_types;
use pneumarm_testkit::{repo, scratch_dir};
use serde_json::{json, Value};

/// Samples per type: enough for every sequence to take lengths 0..=3 somewhere.
const SEEDS: u64 = 6;

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The number in a line `<prefix> N <rest>` of the script's output.
fn count_after(stdout: &str, prefix: &str) -> usize {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starting {prefix:?} in:\n{stdout}"));
    line[prefix.len()..]
        .split_whitespace()
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {line:?}"))
}

#[test]
fn rosbags_encodes_and_decodes_like_us() {
    repo::require_python_modules(&["rosbags", "numpy"]);

    let types: Vec<Value> = all_types()
        .iter()
        .map(|t| {
            let samples: Vec<Value> = (0..SEEDS)
                .map(|seed| {
                    json!({
                        "seed": seed,
                        "json": (t.sample_json)(seed),
                        "cdr_hex": hex(&(t.sample_cdr)(seed)),
                    })
                })
                .collect();
            let fields: Vec<Value> = t
                .fields
                .iter()
                .map(|f| json!({"name": f.name, "ros_type": f.ros_type}))
                .collect();
            json!({
                "type_name": t.type_name,
                "definition": t.definition,
                "schema": t.schema,
                "type_hash": t.type_hash,
                "fields": fields,
                "samples": samples,
            })
        })
        .collect();
    let dir = scratch_dir!("msgs_rosbags");
    let file = dir.join("samples.json");
    std::fs::write(
        &file,
        serde_json::to_string_pretty(&json!({ "types": types })).unwrap(),
    )
    .unwrap();

    let msgs_dir = repo::repo_path("msgs");
    let out = repo::run_python_script(
        "rosbags_crosscheck.py",
        &[file.as_os_str(), msgs_dir.as_os_str()],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    println!("{stdout}");

    let standard = all_types()
        .iter()
        .filter(|t| t.package != "pneumarm_msgs")
        .count();
    assert_eq!(count_after(&stdout, "standard definitions:"), standard);
    assert_eq!(
        count_after(&stdout, "rosbags crosscheck:"),
        all_types().len()
    );
    assert_eq!(count_after(&stdout, "type hashes:"), all_types().len());
    let ok = stdout.lines().filter(|l| l.starts_with("ok   ")).count();
    assert_eq!(ok, all_types().len(), "{stdout}");
    assert!(!stdout.contains("FAIL"), "{stdout}");
}
