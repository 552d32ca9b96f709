//! docs/TOPICS.md against the topic table (`pneumarm_interfaces::topics`): every topic of
//! the table is in the document's table with the same type and QoS, and every topic of the
//! document is in the table (but the ROS 2 system topics: `/parameter_events`, the
//! parameter services, `ros_discovery_info`).

use pneumarm_interfaces::topics::{self, TopicQos};

const DOC: &str = include_str!("../../docs/TOPICS.md");

/// The document's rows: (absolute name, type as `pkg/Type`, QoS).
fn documented() -> Vec<(String, String, TopicQos)> {
    let mut out = Vec::new();
    for line in DOC.lines() {
        let Some(row) = line.strip_prefix("| `") else {
            continue;
        };
        let cells: Vec<&str> = row.split(" | ").collect();
        assert!(cells.len() >= 3, "a row with too few cells: {line}");
        let names: Vec<&str> = cells[0].split('`').step_by(2).collect();
        let first = format!("`{}", cells[0]);
        let first = first.split('`').nth(1).unwrap();
        if !first.starts_with('/') || first.contains('<') || first == "/parameter_events" {
            continue;
        }
        let ty = cells[1].split_whitespace().next().unwrap().to_string();
        let qos = TopicQos::parse(cells[2]).unwrap_or_else(|| panic!("QoS {:?}", cells[2]));
        // `/left_arm/x`, `/right_arm/…` is both arms' x.
        let mut expanded = Vec::new();
        for n in names
            .iter()
            .map(|n| n.trim_start_matches('`'))
            .filter(|n| !n.is_empty())
        {
            let n = n.trim_matches(|c| c == ',' || c == ' ');
            if n.is_empty() {
                continue;
            }
            if let Some(prefix) = n.strip_suffix('…') {
                let leaf = first.rsplit('/').next().unwrap();
                expanded.push(format!("{prefix}{leaf}"));
            } else {
                expanded.push(n.to_string());
            }
        }
        for n in expanded {
            out.push((n, ty.clone(), qos));
        }
    }
    out
}

#[test]
fn docs_topics_md_lists_the_table() {
    let doc = documented();
    assert!(doc.len() > 10, "parsed only {doc:?}");
    let table = topics::all();
    for t in &table {
        let Some((_, ty, qos)) = doc.iter().find(|(n, _, _)| n == t.name) else {
            panic!("{} is not in docs/TOPICS.md", t.name);
        };
        assert_eq!(
            ty.as_str(),
            t.type_name.replacen("/msg/", "/", 1),
            "{}: type",
            t.name
        );
        assert_eq!(*qos, t.qos, "{}: QoS {}", t.name, t.qos.describe());
    }
    for (n, _, _) in &doc {
        assert!(
            table.iter().any(|t| t.name == n),
            "docs/TOPICS.md has {n}, the table not"
        );
    }
}
