//! The binary's own smoke tests. They also make `cargo test --workspace` build `btf-trace`,
//! which the end-to-end tests in `tests/` run.

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

#[test]
fn help_lists_the_contract() {
    let o = bin().arg("--help").output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for flag in [
        "--btf",
        "--btf-cache",
        "--btf-tiles",
        "--btf-tile-size",
        "--btf-size",
        "--btf-interp",
        "--preview",
        "--smooth",
        "--aov",
        "--spp",
        "--max-depth",
        "--camera",
        "--env",
    ] {
        assert!(text.contains(flag), "--help lacks {flag}");
    }
    for verb in ["info", "roll", "synth"] {
        assert!(text.contains(verb), "--help lacks the {verb} command");
    }
}

#[test]
fn info_describes_the_bundled_dataset() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/btf/fabric");
    let o = bin().args(["info", dir]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("37 lights × 37 views"), "{text}");
    assert!(text.contains("64×64"), "{text}");
}

#[test]
fn bad_input_is_one_error_line_and_status_2() {
    let o = bin()
        .args(["info", "/nonexistent/btf/folder"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains("/nonexistent/btf/folder"), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
}
