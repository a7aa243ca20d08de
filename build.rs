//! Records the commit the binary is built from (`git describe --always --dirty`), so that a
//! report or a benchmark run from a copied binary names the code that ran, not the checkout's
//! state when it started. Re-run when the sources or the checkout's HEAD or index change.
use std::process::Command;

fn main() {
    for path in [
        "src",
        "crates",
        "Cargo.toml",
        "Cargo.lock",
        ".git/HEAD",
        ".git/index",
    ] {
        println!("cargo:rerun-if-changed={path}");
    }
    let commit = Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=FLOODSPH_BUILD_COMMIT={commit}");
}
