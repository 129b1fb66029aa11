//! Relative RMSE per channel between two EXR renders of the same size (`‖b − a‖ / ‖a‖`, the
//! figure the benchmark scripts print): `cargo run --release -p tracer --example exr_diff A.exr B.exr`.

use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [a, b] = args.as_slice() else {
        return Err("usage: exr_diff REFERENCE.exr OTHER.exr".into());
    };
    let (wa, ha, pa) = tracer::image_io::read_exr_rgb(Path::new(a))?;
    let (wb, hb, pb) = tracer::image_io::read_exr_rgb(Path::new(b))?;
    if (wa, ha) != (wb, hb) {
        return Err(
            format!("{a} is {wa}x{ha} but {b} is {wb}x{hb}: renders of different sizes").into(),
        );
    }
    let mut num = [0f64; 3];
    let mut den = [0f64; 3];
    for (x, y) in pa.iter().zip(&pb) {
        for c in 0..3 {
            num[c] += ((y[c] - x[c]) as f64).powi(2);
            den[c] += (x[c] as f64).powi(2);
        }
    }
    let rel: Vec<String> = (0..3)
        .map(|c| format!("{:.4}", (num[c] / den[c].max(1e-300)).sqrt()))
        .collect();
    println!("relative RMSE (R G B): {}", rel.join(" "));
    Ok(())
}
