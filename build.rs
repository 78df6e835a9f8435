//! Records the git revision the binary is built from (`epuckd --version`), when there is a
//! git checkout and a `git` to ask; otherwise says so. Nothing else is done at build time.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?;
    let s = s.trim();
    (!s.is_empty()).then(|| s.to_string())
}

fn main() {
    println!("cargo:rerun-if-env-changed=EPUCKD_GIT_REV");
    let rev = match std::env::var("EPUCKD_GIT_REV") {
        // Packagers building from a tarball can pass the revision in.
        Ok(r) if !r.is_empty() => r,
        _ => match git(&["rev-parse", "--short=12", "HEAD"]) {
            Some(rev) => {
                // Rebuild when HEAD moves (a commit, a checkout) in this worktree.
                if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
                    println!("cargo:rerun-if-changed={dir}/HEAD");
                    println!("cargo:rerun-if-changed={dir}/logs/HEAD");
                }
                // ... and when the sources change, for the -dirty mark.
                for d in ["src", "config", "sim/src", "Cargo.toml"] {
                    println!("cargo:rerun-if-changed={d}");
                }
                let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some();
                format!("git {rev}{}", if dirty { "-dirty" } else { "" })
            }
            None => "no git revision".to_string(),
        },
    };
    println!("cargo:rustc-env=EPUCKD_GIT_REV={rev}");
}
