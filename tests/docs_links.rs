//! The documentation is self-contained: every relative link in README.md and docs/ resolves,
//! every docs file a file mentions exists, and nothing points at a document outside the
//! repository.

use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Text files of the repository (sources, docs, configs, units, CI), without build output.
fn text_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            if name != "target" && name != ".git" && !name.starts_with(".tmp") {
                text_files(&p, out);
            }
        } else if [".rs", ".md", ".toml", ".service", ".sh"]
            .iter()
            .any(|x| name.ends_with(x))
            || name == "run"
        {
            out.push(p);
        }
    }
}

/// The targets of `[text](target)` and `![alt](target)` links.
fn links(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        rest = &rest[i + 2..];
        if let Some(j) = rest.find(')') {
            out.push(rest[..j].trim().to_string());
            rest = &rest[j..];
        }
    }
    out
}

fn markdown_files() -> Vec<PathBuf> {
    let mut files = vec![root().join("README.md")];
    let mut docs = Vec::new();
    text_files(&root().join("docs"), &mut docs);
    files.extend(
        docs.into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "md")),
    );
    files
}

#[test]
fn every_relative_link_resolves() {
    let mut broken = Vec::new();
    let mut checked = 0;
    for f in markdown_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        for target in links(&text) {
            if target.is_empty()
                || target.starts_with('#')
                || target.contains("://")
                || target.starts_with("mailto:")
            {
                continue;
            }
            let path = target.split('#').next().unwrap_or("");
            let path = path.split_whitespace().next().unwrap_or("");
            let resolved = f.parent().unwrap().join(path);
            checked += 1;
            if !resolved.exists() {
                broken.push(format!("{}: {target}", f.display()));
            }
        }
    }
    assert!(
        checked > 10,
        "only {checked} links found: is the parser right?"
    );
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}

#[test]
fn every_mentioned_doc_exists_and_nothing_points_outside() {
    // Spelled in pieces so that this file does not match itself.
    let outside = [
        ["algorithm", "-notes"].concat(),
        ["epuck", "-protocols"].concat(),
        ["rust", "-stack.md"].concat(),
        ["peers", ".md"].concat(),
        ["..", "/shared"].concat(),
        ["/work", "/shared"].concat(),
        ["docs/", "readme/"].concat(),
    ];
    let mut files = Vec::new();
    text_files(root(), &mut files);
    assert!(files.len() > 50, "{} files", files.len());
    let mut bad = Vec::new();
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        let rel = f.strip_prefix(root()).unwrap_or(f).display().to_string();
        for (n, line) in text.lines().enumerate() {
            for o in &outside {
                if line.contains(o.as_str()) {
                    bad.push(format!("{rel}:{}: refers to {o}: {line}", n + 1));
                }
            }
            // Every `docs/<name>.md` named in prose or code exists.
            let mut rest = line;
            while let Some(i) = rest.find("docs/") {
                let tail = &rest[i..];
                let end = tail
                    .find(|c: char| !(c.is_ascii_alphanumeric() || "/_.-".contains(c)))
                    .unwrap_or(tail.len());
                let name = tail[..end].trim_end_matches('.');
                if name.ends_with(".md") && !root().join(name).exists() {
                    bad.push(format!("{rel}:{}: {name} does not exist", n + 1));
                }
                rest = &tail[end.max(5)..];
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}
