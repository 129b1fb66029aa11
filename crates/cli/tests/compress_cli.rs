//! `btf-trace compress` end to end on tiny datasets: the file it writes, its report, and bad input
//! (exit 2, one `error:` line, nothing written or overwritten).

use std::path::Path;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_btf-trace"))
}

fn synth(dir: &Path) {
    let o = bin()
        .arg("synth")
        .arg(dir)
        .args(["--size", "8", "--directions", "0:1,30:4", "--format", "png"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn compress(args: &[&std::ffi::OsStr]) -> Output {
    bin().arg("compress").args(args).output().unwrap()
}

fn one_error(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.starts_with("error: "), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing in: {err}");
    }
}

#[test]
fn compress_writes_a_dfmf_file_and_reports_error_ratio_and_time() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("d");
    synth(&data);
    let out = tmp.path().join("d.btf");
    let o = compress(&[
        data.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--components".as_ref(),
        "4".as_ref(),
        "--color-model".as_ref(),
        "ylog".as_ref(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..10], b"!DFMF08FCR");
    for needle in [
        "K = 4 per channel",
        "model 11",
        "relative RMSE vs raw (all 25 slices)",
        "smaller than decoded",
        "time:",
    ] {
        assert!(text.contains(needle), "`{needle}` missing in:\n{text}");
    }
    // 5 views × 5 lights, 8 × 8 texels, K = 4, half: each channel 13 + 2·(4 + 25·4 + 64·4) bytes.
    let body = 3 * (13 + 2 * (4 + 25 * 4 + 64 * 4));
    assert!(bytes.len() > body, "{} bytes", bytes.len());

    // --max-error picks K and says whether the target was met.
    let o = compress(&[
        data.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--max-error".as_ref(),
        "0.1".as_ref(),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("target relative RMSE 0.1: reached"), "{text}");
}

#[test]
fn bad_compress_input_is_one_error_line_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("d");
    synth(&data);
    let out = tmp.path().join("o.btf");
    let o = |extra: &[&str], out: &Path| {
        let mut a: Vec<&std::ffi::OsStr> = vec![data.as_os_str(), "-o".as_ref(), out.as_os_str()];
        a.extend(extra.iter().map(std::ffi::OsStr::new));
        compress(&a)
    };
    one_error(
        &o(&["--components", "0"], &out),
        &["--components 0", "between 1 and 25"],
    );
    one_error(
        &o(&["--components", "26"], &out),
        &["between 1 and 25", "rank bound"],
    );
    one_error(
        &o(&["--max-error", "1.5"], &out),
        &["--max-error 1.5", "(0, 1)"],
    );
    one_error(&o(&[], &data.join("btf.json")), &["must end in .btf"]);
    one_error(
        &o(&[], &tmp.path().join("nowhere/o.btf")),
        &["does not exist"],
    );
    assert!(!out.exists());
    // A dataset folder named like a .btf file is an input, not an output.
    let named = tmp.path().join("set.btf");
    std::fs::rename(&data, &named).unwrap();
    let a: Vec<&std::ffi::OsStr> = vec![named.as_os_str(), "-o".as_ref(), named.as_os_str()];
    one_error(&compress(&a), &["is a folder"]);
    // An unreadable dataset.
    let missing = tmp.path().join("missing");
    let a: Vec<&std::ffi::OsStr> = vec![missing.as_os_str(), "-o".as_ref(), out.as_os_str()];
    one_error(&compress(&a), &["missing"]);
    assert!(!out.exists());
    // An existing output survives a failed run.
    std::fs::write(&out, b"keep").unwrap();
    let a: Vec<&std::ffi::OsStr> = vec![
        named.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--components".as_ref(),
        "99".as_ref(),
    ];
    one_error(&compress(&a), &["99"]);
    assert_eq!(std::fs::read(&out).unwrap(), b"keep");
}
