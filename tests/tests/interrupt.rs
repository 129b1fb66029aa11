//! SIGINT and SIGTERM stop a render within a second or two, write what was accumulated (each
//! pixel divided by its own sample count), say so, and exit non-zero.

use btf_trace_tests::{Plane, Scratch, btf_trace_bin};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn interrupt_with(signal: &str) {
    let tmp = Scratch::new(&format!("interrupt-{signal}"));
    let scene = Plane {
        camera: btf_trace_tests::PlaneCamera::Perspective,
        ..Plane::default()
    }
    .write(tmp.path());
    let out = tmp.join("partial.exr");
    let mut child = Command::new(btf_trace_bin())
        .arg(&scene)
        .args([
            "--width", "48", "--height", "48", "--spp", "200000", "--env", "0.5", "-o",
        ])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the render ended before the signal"
    );
    let sent = Instant::now();
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let deadline = sent + Duration::from_secs(5);
    let exit = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            Instant::now() < deadline,
            "still running 5 s after SIG{signal}"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    let took = sent.elapsed();
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(took < Duration::from_secs(2), "took {took:?} to stop");
    assert!(!exit.success(), "exit status {exit:?}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert!(stderr.contains("partial.exr"), "{stderr}");
    // The partial image is a whole picture: every pixel got samples, and the lit plane is bright.
    let (w, h, px) = tracer::image_io::read_exr_rgb(&out).expect("partial image written");
    assert_eq!((w, h), (48, 48));
    assert!(px.iter().all(|p| p.is_finite()));
    let lit = px.iter().filter(|p| p.max_element() > 0.05).count();
    assert!(lit > px.len() / 4, "only {lit} lit pixels");
}

#[test]
fn sigint_writes_the_partial_image() {
    interrupt_with("INT");
}

#[test]
fn sigterm_writes_the_partial_image() {
    interrupt_with("TERM");
}
