use std::time::Instant;
fn main() {
    let n = 10_000_000;
    let xs: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let a = lsoslam_core::rng::mix64(i as u64);
            let b = lsoslam_core::rng::mix64(a);
            (
                (a >> 11) as f64 / 9.0e15 - 0.5,
                (b >> 11) as f64 / 9.0e15 - 0.5,
            )
        })
        .collect();
    for _ in 0..2 {
        let t = Instant::now();
        let mut s = 0.0;
        for &(y, x) in &xs {
            s += lsoslam_core::trig::atan2(y, x);
        }
        println!(
            "ours atan2 {:.2} ns {s}",
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        );
        let t = Instant::now();
        let mut s = 0.0;
        for &(y, x) in &xs {
            s += y.atan2(x);
        }
        println!(
            "libm atan2 {:.2} ns {s}",
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        );
        let t = Instant::now();
        let mut s = 0.0;
        for &(y, x) in &xs {
            let (a, b) = lsoslam_core::trig::sin_cos(y * 7.0 + x);
            s += a + b;
        }
        println!(
            "ours sincos {:.2} ns {s}",
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        );
        let t = Instant::now();
        let mut s = 0.0;
        for &(y, x) in &xs {
            let (a, b) = (y * 7.0 + x).sin_cos();
            s += a + b;
        }
        println!(
            "libm sincos {:.2} ns {s}",
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        );
        let t = Instant::now();
        let mut s = 0.0;
        for &(y, x) in &xs {
            s += (y.abs() + x.abs() + 0.1).ln();
        }
        println!(
            "libm ln {:.2} ns {s}",
            t.elapsed().as_secs_f64() * 1e9 / n as f64
        );
    }
}
