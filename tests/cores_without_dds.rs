//! The cores build without DDS: the libraries of the plant, the impedance and SAC controllers,
//! the pressure bridge and the ball task, and the in-process stack, list neither ros2-client
//! nor rustdds among their normal dependencies (`cargo tree -e normal -p CORE`, the default
//! features); their node binaries live in pneumarm_ros. And the ball task takes the ball from
//! the plant's parameter file, not from the plant crate.

use std::process::Command;

fn normal_dependencies(package: &str, extra: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let out = Command::new(cargo)
        .args([
            "tree",
            "-e",
            "normal",
            "--prefix",
            "none",
            "--offline",
            "-p",
            package,
        ])
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run cargo tree");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8")
}

fn has_dds(tree: &str) -> Vec<&str> {
    tree.lines()
        .filter(|l| l.starts_with("ros2-client ") || l.starts_with("rustdds "))
        .collect()
}

#[test]
fn the_cores_and_the_stack_build_no_dds() {
    for core in [
        "pneumarm_plant",
        "pneumarm_impedance",
        "pneumarm_sac",
        "pneumarm_bridge",
        "pneumarm_task",
    ] {
        let tree = normal_dependencies(core, &[]);
        assert!(tree.contains(core), "{core} not in its own tree:\n{tree}");
        assert_eq!(has_dds(&tree), Vec::<&str>::new(), "{core}");
    }
    let stack = normal_dependencies("pneumarm_stack", &[]);
    assert!(stack.contains("pneumarm_plant"), "{stack}");
    assert_eq!(has_dds(&stack), Vec::<&str>::new(), "pneumarm_stack");
    // The check can fail: the package of the node binaries has DDS.
    let nodes = normal_dependencies("pneumarm_ros", &[]);
    assert!(nodes.contains("pneumarm_plant"), "{nodes}");
    assert!(!has_dds(&nodes).is_empty(), "{nodes}");
}

#[test]
fn the_task_does_not_depend_on_the_plant() {
    let tree = normal_dependencies("pneumarm_task", &[]);
    assert!(tree.contains("pneumarm_task "), "{tree}");
    assert!(
        !tree.lines().any(|l| l.starts_with("pneumarm_plant ")),
        "pneumarm_task depends on pneumarm_plant:\n{tree}"
    );
    // The check can fail: the in-process stack does depend on the plant.
    let stack = normal_dependencies("pneumarm_stack", &[]);
    assert!(
        stack.lines().any(|l| l.starts_with("pneumarm_plant ")),
        "{stack}"
    );
}
