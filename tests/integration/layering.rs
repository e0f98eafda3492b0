//! The layering drawn in the workspace is true in the code, at two levels:
//! - **crates**: each crate depends only on the crates before it in the order of the root
//!   `Cargo.toml` (core ← lidartrack ← studies ← the command), so the product never depends on
//!   the studies and the core on nothing of the project's;
//! - **modules**: inside each library crate, a module refers only to modules of the layers above
//!   its own row of the table in that crate's `lib.rs`, never to one of its own row or below.
//!   References are `crate::name` paths in code outside comments and unit-test modules; in
//!   `lidartrack` the core's re-exported modules sit above every row.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Layer index of every top-level module, read from lib.rs's "Modules, by layer" table.
fn layers(lib_rs: &str) -> BTreeMap<String, usize> {
    let mut out = BTreeMap::new();
    let table = lib_rs
        .split("## Modules, by layer")
        .nth(1)
        .expect("lib.rs has a '## Modules, by layer' section");
    let rows = table
        .lines()
        .skip(1) // the rest of the heading's line
        .take_while(|l| l.starts_with("//!"))
        .filter(|l| l.starts_with("//! |") && !l.contains("|---"))
        .skip(1); // the header
    for (layer, row) in rows.enumerate() {
        let modules = row.split('|').nth(2).expect("a modules column");
        for name in modules.split(',') {
            let name = name.trim().trim_start_matches("[`").trim_start_matches('`');
            let name = name.split('`').next().unwrap_or_default();
            assert!(!name.is_empty(), "empty module name in row {row:?}");
            out.insert(name.to_string(), layer);
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without comments and without its `#[cfg(test)] mod tests { … }`.
fn code_of(text: &str) -> String {
    let cut = text.find("#[cfg(test)]\nmod tests").unwrap_or(text.len());
    text[..cut]
        .lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// `crate::a` and the names inside `crate::{a, b::c}`.
fn referenced(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for part in group[..end].split(',') {
                let name: String = part
                    .trim()
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                out.push(name);
            }
        } else {
            out.push(
                rest.chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect(),
            );
        }
    }
    out.retain(|n| !n.is_empty());
    out
}

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The module violations of one library crate (`crates/NAME`); `above` are names every module
/// may use (the core's modules, re-exported by `lidartrack`).
fn module_violations(crate_dir: &Path, above: &[&str]) -> Vec<String> {
    let src = crate_dir.join("src");
    let layer = layers(&std::fs::read_to_string(src.join("lib.rs")).unwrap());
    assert!(layer.len() >= 3, "{}: a table of modules", src.display());
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut violations = Vec::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let top = top.trim_end_matches(".rs").to_string();
        if top == "lib" {
            continue; // the crate root may use everything
        }
        let Some(&own) = layer.get(&top) else {
            violations.push(format!(
                "{}: module `{top}` is not in lib.rs's table",
                f.display()
            ));
            continue;
        };
        let code = code_of(&std::fs::read_to_string(&f).unwrap());
        for name in referenced(&code) {
            // the crate roots re-export the error types
            let name = match name.as_str() {
                "Error" | "Result" => "error".to_string(),
                _ => name,
            };
            if name == top || above.contains(&name.as_str()) {
                continue;
            }
            match layer.get(&name) {
                Some(&l) if l < own => {}
                Some(_) => violations.push(format!(
                    "{}: `{top}` (layer {own}) uses `crate::{name}` (layer {})",
                    f.display(),
                    layer[&name]
                )),
                None => violations.push(format!(
                    "{}: `crate::{name}` is not a module of lib.rs's table",
                    f.display()
                )),
            }
        }
    }
    violations
}

#[test]
fn every_module_uses_only_the_layers_above_it() {
    let crates = workspace().join("crates");
    let core = [
        "error",
        "text",
        "types",
        "detect",
        "classify",
        "motion",
        "resegment",
        "track",
        "eval",
    ];
    let mut violations = module_violations(&crates.join("lidartrack-core"), &[]);
    violations.extend(module_violations(&crates.join("lidartrack"), &core));
    violations.extend(module_violations(&crates.join("lidartrack-studies"), &[]));
    violations.sort();
    violations.dedup();
    assert!(violations.is_empty(), "{}", violations.join("\n"));
}

/// The project's crates a manifest depends on (normal dependencies, not dev- or build-).
fn project_dependencies(manifest: &Path, ours: &[&str]) -> Vec<String> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut out = Vec::new();
    let mut in_deps = false;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            in_deps = line == "[dependencies]";
            continue;
        }
        if !in_deps {
            continue;
        }
        let name = line
            .split(['=', '.', ' '])
            .next()
            .unwrap_or_default()
            .trim();
        if ours.contains(&name) {
            out.push(name.to_string());
        }
    }
    out
}

#[test]
fn every_crate_depends_only_on_the_crates_before_it() {
    let root = workspace();
    // The order of the root manifest's comment, lowest first; the Python package sits beside
    // the command (it may use the product, never the studies).
    let order = [
        ("lidartrack-core", "crates/lidartrack-core/Cargo.toml"),
        ("lidartrack", "crates/lidartrack/Cargo.toml"),
        ("lidartrack-studies", "crates/lidartrack-studies/Cargo.toml"),
        ("lidartrack-cli", "Cargo.toml"),
    ];
    let ours: Vec<&str> = order.iter().map(|(n, _)| *n).collect();
    let mut violations = Vec::new();
    for (i, (name, manifest)) in order.iter().enumerate() {
        for dep in project_dependencies(&root.join(manifest), &ours) {
            let j = ours.iter().position(|n| *n == dep).unwrap();
            if j >= i {
                violations.push(format!("{name} depends on {dep}, which comes after it"));
            }
        }
    }
    let py = project_dependencies(&root.join("python/Cargo.toml"), &ours);
    if py
        .iter()
        .any(|d| d == "lidartrack-studies" || d == "lidartrack-cli")
    {
        violations.push(format!("the Python package depends on {py:?}"));
    }
    assert!(violations.is_empty(), "{}", violations.join("\n"));
    // The checker reads what it should: the product depends on the core.
    let product = project_dependencies(&root.join(order[1].1), &ours);
    assert_eq!(product, ["lidartrack-core"]);
    let cli = project_dependencies(&root.join("Cargo.toml"), &ours);
    assert_eq!(cli, ["lidartrack", "lidartrack-studies"]);
}

#[test]
fn the_checker_sees_grouped_and_plain_paths_and_skips_comments_and_tests() {
    let code = code_of(
        "use crate::{error::Error, types};\n// crate::sim\nfn f() { crate::track::x(); }\n\
         #[cfg(test)]\nmod tests { use crate::kitti; }\n",
    );
    assert_eq!(referenced(&code), ["error", "types", "track"]);
}
