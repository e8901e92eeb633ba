//! Workspace rules that no compiler checks: the direction of dependencies, lints inherited everywhere,
//! versions declared once.

use std::fs;

use crate::util::workspace_root;

/// Internal crates each crate may depend on (normal dependencies), per ARCHITECTURE.md.
const ALLOWED: &[(&str, &[&str])] = &[
    ("radar-hal", &[]),
    ("iwr1843-config", &["radar-hal"]),
    ("dca1000", &["radar-hal"]),
    ("radartrack-core", &["radar-hal"]),
    ("radartrack-ros2", &["radar-hal", "radartrack-core"]),
    (
        "radartrack-cli",
        &["radar-hal", "iwr1843-config", "dca1000", "radartrack-core", "radartrack-ros2"],
    ),
    ("tests", &["radartrack-cli", "radar-hal", "iwr1843-config", "dca1000"]),
];

const INTERNAL: &[&str] = &[
    "radar-hal",
    "iwr1843-config",
    "dca1000",
    "radartrack-core",
    "radartrack-ros2",
    "radartrack-cli",
];

fn manifest(dir: &str) -> toml::Table {
    let text = fs::read_to_string(workspace_root().join(dir).join("Cargo.toml")).unwrap();
    text.parse().unwrap()
}

#[test]
fn dependencies_point_one_way() {
    for (dir, allowed) in ALLOWED {
        let m = manifest(dir);
        let deps = m.get("dependencies").and_then(|d| d.as_table()).cloned().unwrap_or_default();
        for name in deps.keys().filter(|k| INTERNAL.contains(&k.as_str())) {
            assert!(allowed.contains(&name.as_str()), "{dir} must not depend on {name}");
        }
    }
}

#[test]
fn core_never_depends_on_a_hardware_crate() {
    let m = manifest("radartrack-core");
    for section in ["dependencies", "dev-dependencies"] {
        if let Some(deps) = m.get(section).and_then(|d| d.as_table()) {
            for hw in ["dca1000", "iwr1843-config", "serialport", "socket2"] {
                assert!(!deps.contains_key(hw), "radartrack-core {section} must not include {hw}");
            }
        }
    }
}

#[test]
fn every_crate_inherits_lints_and_versions() {
    for (dir, _) in ALLOWED {
        let m = manifest(dir);
        assert_eq!(
            m["lints"]["workspace"].as_bool(),
            Some(true),
            "{dir}: [lints] workspace = true"
        );
        let package = m["package"].as_table().unwrap();
        assert_eq!(
            package["version"]["workspace"].as_bool(),
            Some(true),
            "{dir}: version.workspace = true"
        );
        for section in ["dependencies", "dev-dependencies", "build-dependencies"] {
            for (name, spec) in m.get(section).and_then(|d| d.as_table()).into_iter().flatten() {
                let inherited =
                    spec.as_table().and_then(|t| t.get("workspace")).and_then(toml::Value::as_bool);
                assert_eq!(
                    inherited,
                    Some(true),
                    "{dir}: {section}.{name} must use `workspace = true`"
                );
            }
        }
    }
}
