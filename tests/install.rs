//! `cargo install --path .` works from the checkout: the installed binary
//! runs and validates the shipped paper study. Alone in its file, so no
//! other test runs the binary while cargo may be rewriting it.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn cargo_install_gives_a_working_binary() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dest = tempfile::tempdir().unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let o = Command::new(cargo)
        .args(["install", "--locked", "--offline", "--quiet", "--path"])
        .arg(&root)
        .arg("--root")
        .arg(dest.path())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "cargo install failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let bin = dest.path().join("bin/vbi-study");
    let o = Command::new(&bin).arg("--version").output().unwrap();
    assert!(o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        format!("vbi-study {}", env!("CARGO_PKG_VERSION"))
    );
    let o = Command::new(&bin)
        .arg("validate")
        .arg(root.join("studies/paper-three-span.yaml"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
