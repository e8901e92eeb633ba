//! Every library crate is ready for the package registry (issue 17): licence files in its package, the
//! metadata the registry and docs.rs show, one workspace version with a CHANGELOG entry, path
//! dependencies that carry that version, and CI packaging them (`scripts/test-all.sh`).

use std::fs;

use crate::util::workspace_root;

const LIBRARIES: [&str; 6] = [
    "radar-hal",
    "iwr1843-config",
    "dca1000",
    "radartrack-core",
    "radartrack-cli",
    "radartrack-ros2",
];

fn manifest(dir: &str) -> toml::Table {
    fs::read_to_string(workspace_root().join(dir).join("Cargo.toml")).unwrap().parse().unwrap()
}

#[test]
fn every_library_crate_carries_its_licences_and_registry_metadata() {
    let root = workspace_root();
    let workspace = manifest(".");
    let package = workspace["workspace"]["package"].as_table().unwrap();
    let version = package["version"].as_str().unwrap();
    assert_ne!(version, "0.0.0");
    assert_eq!(package["license"].as_str(), Some("MIT OR Apache-2.0"));
    // The project has no public repository: no crate names one (an invented address would mislead).
    assert!(!package.contains_key("repository"), "no invented repository address");
    assert!(package["rust-version"].as_str().is_some(), "the MSRV is stated");
    assert!(!package.contains_key("publish"), "the workspace does not forbid publishing");
    for licence in ["LICENSE-MIT", "LICENSE-APACHE"] {
        assert!(fs::metadata(root.join(licence)).is_ok_and(|m| m.len() > 500), "{licence}");
    }
    let deps = workspace["workspace"]["dependencies"].as_table().unwrap();
    for crate_dir in LIBRARIES {
        let m = manifest(crate_dir);
        let p = m["package"].as_table().unwrap();
        assert!(!p.contains_key("publish"), "{crate_dir} may be published");
        assert!(
            p["description"].as_str().is_some_and(|d| d.len() > 20),
            "{crate_dir}: description"
        );
        assert!(!p.contains_key("repository"), "{crate_dir}: no invented repository address");
        for inherited in ["license", "rust-version", "version", "edition"] {
            assert_eq!(
                p[inherited]["workspace"].as_bool(),
                Some(true),
                "{crate_dir}: {inherited}.workspace"
            );
        }
        let readme = p["readme"].as_str().unwrap_or_else(|| panic!("{crate_dir}: readme"));
        let text = fs::read_to_string(root.join(crate_dir).join(readme)).unwrap();
        assert!(text.contains("MSRV"), "{crate_dir}'s README states the MSRV");
        assert!(text.contains("# Features"), "{crate_dir}'s README documents its features");
        let keywords = p["keywords"].as_array().unwrap();
        assert!((1..=5).contains(&keywords.len()), "{crate_dir}: 1 to 5 keywords");
        assert!(!p["categories"].as_array().unwrap().is_empty(), "{crate_dir}: categories");
        assert!(m["package"]["metadata"]["docs"]["rs"].is_table(), "{crate_dir}: docs.rs metadata");
        for licence in ["LICENSE-MIT", "LICENSE-APACHE"] {
            // Read through the link: the package gets the file's contents.
            let text = fs::read_to_string(root.join(crate_dir).join(licence)).unwrap();
            assert_eq!(
                text,
                fs::read_to_string(root.join(licence)).unwrap(),
                "{crate_dir}/{licence}"
            );
        }
        assert_eq!(
            deps[crate_dir]["version"].as_str(),
            Some(version),
            "the workspace's path dependency on {crate_dir} carries the version"
        );
    }
    assert_eq!(manifest("tests")["package"]["publish"].as_bool(), Some(false));
    let changelog = fs::read_to_string(root.join("CHANGELOG.md")).unwrap();
    assert!(changelog.contains(&format!("## [{version}]")), "CHANGELOG.md has {version}");
    let ci = fs::read_to_string(root.join("scripts").join("test-all.sh")).unwrap();
    assert!(
        ci.contains("cargo package --workspace --exclude radartrack-tests --locked"),
        "CI packages the library crates"
    );
}
